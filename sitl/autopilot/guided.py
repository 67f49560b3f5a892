"""Rover GUIDED mode: SET_POSITION_TARGET_LOCAL_NED to steering and throttle, as ArduPilot Rover.

Targets (``GuidedTarget``) come from :func:`target_from_local_ned`, which follows ArduPilot
Rover's handling of the type mask: a velocity alone sets heading-and-speed (course from the
velocity vector, speed its norm, limited to WP_SPEED); velocity plus yaw sets that heading with
the speed signed by ``vx`` (negative drives backwards); velocity plus yaw rate sets turn rate and
speed; a position drives to that point. Acceleration must be ignored (bit set) or the message is
refused; as ArduPilot, one bit of a group set ignores the whole group. Frames: LOCAL_NED /
LOCAL_OFFSET_NED (north-east-down velocities) and BODY_NED / BODY_OFFSET_NED (forward-right
velocities, rotated by the current yaw).

:class:`GuidedController` turns the active target into normalized steering (+1 full right) and
throttle (+1 full forward, negative brakes or reverses) with a heading P controller and a speed
feed-forward + PI controller. A velocity / heading / turn-rate target older than 3 s is dropped
and the rover stops, as ``ModeGuided::update`` (Rover/mode_guided.cpp: a fixed 3000 ms, "target
not received last 3secs, stopping"; Rover has no parameter for it, unlike Copter's
GUID_TIMEOUT); a reached position target also stops it.

Frames inside: heading radians CCW from east (ENU), as the rest of the project; MAVLink's yaw is
clockwise from north, converted here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.angles import wrap_pi

POS_IGNORE = 0b111
VEL_IGNORE = 0b111 << 3
ACC_IGNORE = 0b111 << 6
FORCE_SET = 1 << 9
YAW_IGNORE = 1 << 10
YAW_RATE_IGNORE = 1 << 11

#: s after the last heading / turn-rate target before GUIDED stops (ModeGuided::update's 3000 ms)
TARGET_TIMEOUT_S = 3.0

LOCAL_FRAMES = (mavlink.MAV_FRAME_LOCAL_NED, mavlink.MAV_FRAME_LOCAL_OFFSET_NED)
BODY_FRAMES = (mavlink.MAV_FRAME_BODY_NED, mavlink.MAV_FRAME_BODY_OFFSET_NED)


def ned_yaw_to_heading(yaw: float) -> float:
    """MAVLink yaw (clockwise from north) to heading (CCW from east)."""
    return wrap_pi(math.pi / 2.0 - yaw)


def heading_to_ned_yaw(heading: float) -> float:
    """Heading (CCW from east) to MAVLink yaw (clockwise from north), in [-pi, pi)."""
    return wrap_pi(math.pi / 2.0 - heading)


class SubMode(Enum):
    """What GUIDED is doing (ArduPilot Rover's ModeGuided::SubMode)."""

    STOP = "stop"
    HEADING_AND_SPEED = "heading_and_speed"
    TURN_RATE_AND_SPEED = "turn_rate_and_speed"
    WP = "wp"


@dataclass(frozen=True, slots=True)
class GuidedTarget:
    """One accepted target: heading (ENU rad) or turn rate (rad/s CCW) and signed speed, or a
    position (ENU metres)."""

    submode: SubMode
    speed: float = 0.0
    heading: float = 0.0
    turn_rate: float = 0.0
    position: tuple[float, float] | None = None


def target_from_local_ned(msg, heading_now: float, position_now: np.ndarray,
                          speed_max: float) -> GuidedTarget | str:
    """Decode a SET_POSITION_TARGET_LOCAL_NED into a target, or a reason it is refused."""
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in LOCAL_FRAMES and frame not in BODY_FRAMES:
        return f"frame {frame} not supported"
    values = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.yaw, msg.yaw_rate)
    if not all(math.isfinite(float(v)) for v in values):
        return "non-finite field"
    # As ArduPilot: any bit of a group set ignores the whole group.
    pos_ignore = bool(mask & POS_IGNORE)
    vel_ignore = bool(mask & VEL_IGNORE)
    acc_ignore = bool(mask & ACC_IGNORE)
    yaw_ignore = bool(mask & YAW_IGNORE)
    yaw_rate_ignore = bool(mask & YAW_RATE_IGNORE)
    if not acc_ignore:
        return "acceleration must be ignored"
    yaw_now = heading_to_ned_yaw(heading_now)
    body = frame in BODY_FRAMES

    if not pos_ignore:
        north, east = float(msg.x), float(msg.y)
        if body:
            north, east = (north * math.cos(yaw_now) - east * math.sin(yaw_now),
                           north * math.sin(yaw_now) + east * math.cos(yaw_now))
        if frame != mavlink.MAV_FRAME_LOCAL_NED:
            return GuidedTarget(SubMode.WP, speed=speed_max,
                                position=(float(position_now[0]) + east,
                                          float(position_now[1]) + north))
        return GuidedTarget(SubMode.WP, speed=speed_max, position=(east, north))

    speed = 0.0
    target_yaw = yaw_now
    if not vel_ignore:
        vn, ve = float(msg.vx), float(msg.vy)
        if body:
            vn, ve = (vn * math.cos(yaw_now) - ve * math.sin(yaw_now),
                      vn * math.sin(yaw_now) + ve * math.cos(yaw_now))
        speed = min(math.hypot(vn, ve), speed_max)
        target_yaw = math.atan2(ve, vn)
    if not yaw_ignore:
        target_yaw = float(msg.yaw) + (yaw_now if body else 0.0)
    speed_dir = -1.0 if (not vel_ignore and not (yaw_ignore and yaw_rate_ignore)
                         and float(msg.vx) < 0) else 1.0

    if not vel_ignore and yaw_ignore and not yaw_rate_ignore:
        return GuidedTarget(SubMode.TURN_RATE_AND_SPEED, speed=speed_dir * speed,
                            turn_rate=-float(msg.yaw_rate))
    if not vel_ignore or not yaw_ignore:
        return GuidedTarget(SubMode.HEADING_AND_SPEED, speed=speed_dir * speed,
                            heading=ned_yaw_to_heading(target_yaw))
    if not yaw_rate_ignore:
        return GuidedTarget(SubMode.TURN_RATE_AND_SPEED, speed=0.0,
                            turn_rate=-float(msg.yaw_rate))
    return "nothing to do in type_mask"


@dataclass(slots=True)
class GuidedGains:
    """Controller settings (ArduPilot Rover parameter names in brackets)."""

    cruise_speed: float = 2.0  # CRUISE_SPEED, m/s
    cruise_throttle: float = 0.3  # CRUISE_THROTTLE / 100
    speed_p: float = 0.2  # ATC_SPEED_P
    speed_i: float = 0.2  # ATC_SPEED_I
    brake: bool = True  # ATC_BRAKE
    steer_p: float = 2.0  # ATC_STR_ANG_P, steering rad per rad of heading error
    steer_max: float = math.radians(30.0)  # STEER_MAX_DEG
    wheelbase: float = 0.33  # WHEELBASE_M
    wp_radius: float = 1.0  # a position target is reached inside this, m


class GuidedController:
    """GUIDED mode state and its steering / throttle controllers."""

    def __init__(self, gains: GuidedGains | None = None) -> None:
        self.gains = gains or GuidedGains()
        self.target: GuidedTarget = GuidedTarget(SubMode.STOP)
        self.target_time: float | None = None
        self._integrator = 0.0
        self.timeouts = 0

    def enter(self) -> None:
        """Entering GUIDED starts stopped, as ArduPilot (``start_stop``)."""
        self.target = GuidedTarget(SubMode.STOP)
        self.target_time = None
        self._integrator = 0.0

    def set_target(self, target: GuidedTarget, now: float) -> None:
        """Accept a new target at ``now``."""
        self.target = target
        self.target_time = now

    def check_timeout(self, now: float) -> bool:
        """Drop a stale velocity / heading / turn-rate target; True exactly once when it does."""
        t = self.target
        if (t.submode in (SubMode.HEADING_AND_SPEED, SubMode.TURN_RATE_AND_SPEED)
                and self.target_time is not None and now - self.target_time > TARGET_TIMEOUT_S):
            self.target = GuidedTarget(SubMode.STOP)
            self.timeouts += 1
            return True
        return False

    def reset(self) -> None:
        """Clear the speed integrator (on disarm or mode change)."""
        self._integrator = 0.0

    def speed_control(self, target_speed: float, speed: float, dt: float) -> float:
        """Normalized throttle for ``target_speed`` given the measured signed ``speed``."""
        g = self.gains
        if abs(target_speed) < 1e-3 and abs(speed) < 0.1:
            self._integrator = 0.0
            return 0.0
        err = target_speed - speed
        self._integrator = float(np.clip(self._integrator + g.speed_i * err * dt, -0.5, 0.5))
        ff = target_speed / g.cruise_speed * g.cruise_throttle
        out = ff + g.speed_p * err + self._integrator
        if not g.brake and target_speed >= 0:
            out = max(out, 0.0)
        return float(np.clip(out, -1.0, 1.0))

    def steering_to_heading(self, heading_target: float, heading: float, speed: float) -> float:
        """Normalized steering (+ right) turning ``heading`` toward ``heading_target``."""
        g = self.gains
        err = wrap_pi(heading_target - heading)
        delta_left = g.steer_p * err
        if speed < -0.05:
            delta_left = -delta_left
        return float(np.clip(-delta_left / g.steer_max, -1.0, 1.0))

    def steering_for_turn_rate(self, turn_rate: float, speed: float) -> float:
        """Normalized steering for a CCW turn rate at ``speed`` (bicycle model)."""
        g = self.gains
        if abs(speed) < 0.1:
            return 0.0
        delta_left = math.atan(g.wheelbase * turn_rate / speed)
        return float(np.clip(-delta_left / g.steer_max, -1.0, 1.0))

    def update(self, now: float, heading: float, speed: float, position: np.ndarray,
               dt: float) -> tuple[float, float]:
        """(steering, throttle) normalized for the current target."""
        t = self.target
        if t.submode == SubMode.WP and t.position is not None:
            dx = t.position[0] - float(position[0])
            dy = t.position[1] - float(position[1])
            dist = math.hypot(dx, dy)
            if dist < self.gains.wp_radius:
                self.target = GuidedTarget(SubMode.STOP)
                return 0.0, self.speed_control(0.0, speed, dt)
            v = min(t.speed, max(0.5, dist * 0.5))
            return (self.steering_to_heading(math.atan2(dy, dx), heading, speed),
                    self.speed_control(v, speed, dt))
        if t.submode == SubMode.HEADING_AND_SPEED:
            return (self.steering_to_heading(t.heading, heading, speed),
                    self.speed_control(t.speed, speed, dt))
        if t.submode == SubMode.TURN_RATE_AND_SPEED:
            return (self.steering_for_turn_rate(t.turn_rate, speed),
                    self.speed_control(t.speed, speed, dt))
        return 0.0, self.speed_control(0.0, speed, dt)
