"""Copter flight modes for the notional position-controlled UAV (``sitl.copter.Copter``).

The emulated autopilot reports MAV_TYPE_QUADROTOR and ArduCopter's mode numbers, so a ground
station, MAVSDK and pymavlink's mode tables treat it as an ArduCopter multirotor. The airframe's
inner loops live in the model; this module is the mode logic that turns what the companion sends
into the model's setpoints (velocity, altitude, heading), working on the autopilot's navigation
estimate (the sensor-based ``NavEstimate``), never on the truth.

Modes (ArduCopter numbers):

* STABILIZE (0, the boot mode): the notional airframe has no attitude to stabilize, so the sticks
  (RC_CHANNELS_OVERRIDE on RCMAP_ROLL 1, RCMAP_PITCH 2, RCMAP_THROTTLE 3, RCMAP_YAW 4) are
  velocity demands: roll right / pitch forward (low pulse) up to WPNAV_SPEED, throttle above or
  below mid-stick climbs / descends at up to PILOT_SPEED_UP / PILOT_SPEED_DN, yaw turns. A
  channel without a live override reverts to its failsafe value (throttle 1000: descend and stay
  on the ground). Arming here needs the throttle low.
* GUIDED (4): SET_POSITION_TARGET_LOCAL_NED (:func:`copter_target_from_local_ned`) and
  MAV_CMD_NAV_TAKEOFF. A *position* target flies there at up to WPNAV_SPEED (P gain PSC_POSXY_P)
  and holds it; it never times out. A *velocity* target is flown as given (its vertical part
  too: a zero vertical velocity holds the altitude it had when the vertical part went to zero);
  GUID_TIMEOUT (3 s) after the last one the velocity target is set to zero, the copter
  decelerates at the airframe's limit, and once slower than :data:`STOPPED_MPS` it holds the
  position where it stopped (a hover), yaw held, until a new target comes (ArduCopter's
  ``ModeGuided::velaccel_control_run``: "set velocity to zero and stop rotating if no updates
  received for 3 seconds"; it sends no STATUSTEXT, the event is counted in
  ``SimVehicle.stats["guided_timeouts"]``). Entering GUIDED in the air holds the current
  position. NAV_TAKEOFF (param7 = altitude in m above home) is accepted only armed, in GUIDED and
  on the ground; it climbs at WPNAV_SPEED_UP straight up and then holds the position; a target
  received during the climb replaces the take-off. On the ground a target does not lift the
  copter unless it climbs.
* LAND (9): holds the horizontal position where it was entered (after braking), descends at
  WPNAV_SPEED_DN down to LAND_ALT_LOW above home and at LAND_SPEED below; once on the ground for
  LAND_DET_S (ArduCopter's land detector, 1 s) the motors are disarmed.
* BRAKE (17): decelerates at the airframe's limit and holds the position where it stopped.

In every mode, armed and on the ground for DISARM_DELAY (10 s) without taking off: auto-disarm
(ArduCopter's ``auto_disarm_check``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.guided import (
    ACC_IGNORE,
    BODY_FRAMES,
    LOCAL_FRAMES,
    POS_IGNORE,
    VEL_IGNORE,
    YAW_IGNORE,
    heading_to_ned_yaw,
    ned_yaw_to_heading,
)

COPTER_STABILIZE, COPTER_GUIDED, COPTER_LAND, COPTER_BRAKE = 0, 4, 9, 17
#: below this ground speed (m/s) a braking copter counts as stopped and holds its position
STOPPED_MPS = 0.2


class Hold(Enum):
    """What the horizontal controller of GUIDED / LAND / BRAKE is doing."""

    IDLE = "idle"  # on the ground, nothing to fly
    TAKEOFF = "takeoff"
    POSITION = "position"  # fly to / hold ``position``
    VELOCITY = "velocity"  # fly ``velocity``
    BRAKE = "brake"  # decelerate, then hold where stopped


@dataclass(frozen=True, slots=True)
class CopterTarget:
    """A decoded SET_POSITION_TARGET_LOCAL_NED: a position (ENU m, z above the EKF origin) or
    a velocity (ENU m/s), and a heading (rad CCW from east) or None to hold yaw."""

    position: tuple[float, float, float] | None = None
    velocity: tuple[float, float, float] | None = None
    heading: float | None = None


def copter_target_from_local_ned(msg, heading_now: float,
                                 position_now: np.ndarray) -> CopterTarget | str:
    """Decode a SET_POSITION_TARGET_LOCAL_NED for a copter, or the reason it is refused.

    As ArduCopter: any bit of a group set ignores the whole group; frames LOCAL_NED (position
    relative to the EKF origin), LOCAL_OFFSET_NED (relative to the vehicle), BODY_NED and
    BODY_OFFSET_NED (forward-right-down, rotated by the current yaw). A position with a velocity
    is flown as the position. Acceleration targets are not supported (the bits must be set).
    """
    mask = int(msg.type_mask)
    frame = int(msg.coordinate_frame)
    if frame not in LOCAL_FRAMES and frame not in BODY_FRAMES:
        return f"frame {frame} not supported"
    values = (msg.x, msg.y, msg.z, msg.vx, msg.vy, msg.vz, msg.yaw, msg.yaw_rate)
    if not all(math.isfinite(float(v)) for v in values):
        return "non-finite field"
    if not mask & ACC_IGNORE:
        return "acceleration must be ignored"
    yaw_now = heading_to_ned_yaw(heading_now)
    body = frame in BODY_FRAMES
    heading = None
    if not mask & YAW_IGNORE:
        heading = ned_yaw_to_heading(float(msg.yaw) + (yaw_now if body else 0.0))

    def rotate(north: float, east: float) -> tuple[float, float]:
        if not body:
            return north, east
        c, s = math.cos(yaw_now), math.sin(yaw_now)
        return north * c - east * s, north * s + east * c

    if not mask & POS_IGNORE:
        north, east = rotate(float(msg.x), float(msg.y))
        up = -float(msg.z)
        if frame == mavlink.MAV_FRAME_LOCAL_NED:
            return CopterTarget(position=(east, north, up), heading=heading)
        p = position_now
        return CopterTarget(position=(float(p[0]) + east, float(p[1]) + north,
                                      float(p[2]) + up), heading=heading)
    if not mask & VEL_IGNORE:
        north, east = rotate(float(msg.vx), float(msg.vy))
        return CopterTarget(velocity=(east, north, -float(msg.vz)), heading=heading)
    return "nothing to do in type_mask"


@dataclass(slots=True)
class CopterGains:
    """Mode settings, from the autopilot's parameters (ArduCopter names; SI units here)."""

    wp_speed: float = 5.0  # WPNAV_SPEED / 100, m/s
    speed_up: float = 2.5  # WPNAV_SPEED_UP / 100
    speed_down: float = 1.5  # WPNAV_SPEED_DN / 100
    pilot_speed_up: float = 2.5  # PILOT_SPEED_UP / 100
    pilot_speed_down: float = 1.5  # PILOT_SPEED_DN / 100
    land_speed: float = 0.5  # LAND_SPEED / 100
    land_alt_low: float = 10.0  # LAND_ALT_LOW / 100, m
    pos_p: float = 1.0  # PSC_POSXY_P, (m/s) per m
    alt_p: float = 1.0  # PSC_POSZ_P, (m/s) per m
    timeout: float = 3.0  # GUID_TIMEOUT, s
    disarm_delay: float = 10.0  # DISARM_DELAY, s
    land_detect: float = 1.0  # land detector trigger time, s
    yaw_rate: float = math.radians(90.0)  # pilot yaw rate at full stick, rad/s


@dataclass(frozen=True, slots=True)
class Setpoint:
    """What the mode asks of the airframe this step."""

    velocity: tuple[float, float, float]
    altitude: float | None
    heading: float | None


class CopterModes:
    """Mode state of one copter: the active hold, its targets, the land and disarm timers."""

    def __init__(self, gains: CopterGains | None = None) -> None:
        self.gains = gains or CopterGains()
        self.hold = Hold.IDLE
        self.position: tuple[float, float, float] | None = None
        self.velocity = (0.0, 0.0, 0.0)
        self.altitude: float | None = None
        self.heading: float | None = None
        self.target_time: float | None = None
        self.takeoff_altitude: float | None = None
        self.ground_since: float | None = None
        self.timeouts = 0

    # ------------------------------------------------------------------ transitions
    def enter(self, mode: int, airborne: bool, position: np.ndarray) -> None:
        """A mode change (or arming / disarming) to ``mode``: start from a safe hold."""
        self.target_time = None
        self.takeoff_altitude = None
        self.heading = None
        if not airborne:
            self.hold, self.position, self.altitude = Hold.IDLE, None, None
            return
        if mode in (COPTER_GUIDED, COPTER_BRAKE, COPTER_LAND):
            self.hold = Hold.BRAKE
            self.position = None
            self.altitude = float(position[2])

    def takeoff(self, altitude_above_home: float, home_z: float, now: float) -> None:
        """Start a GUIDED take-off to ``altitude_above_home`` (the caller checked the state)."""
        self.hold = Hold.TAKEOFF
        self.takeoff_altitude = home_z + float(altitude_above_home)
        self.altitude = self.takeoff_altitude
        self.position = None
        self.target_time = now

    def set_target(self, target: CopterTarget, now: float, position: np.ndarray) -> None:
        """Accept a GUIDED target at ``now``."""
        self.target_time = now
        self.heading = target.heading
        if target.position is not None:
            self.hold = Hold.POSITION
            self.position = target.position
            self.altitude = target.position[2]
            return
        assert target.velocity is not None
        was_climbing = self.hold is not Hold.VELOCITY or self.velocity[2] != 0.0
        self.hold = Hold.VELOCITY
        self.velocity = target.velocity
        if target.velocity[2] != 0.0:
            self.altitude = None
        elif was_climbing or self.altitude is None:
            self.altitude = float(position[2])

    # ------------------------------------------------------------------ per step
    def guided(self, now: float, nav_position: np.ndarray, nav_velocity: np.ndarray,
               on_ground: bool) -> tuple[Setpoint, bool]:
        """GUIDED's setpoint; the flag is True on the step a velocity target times out."""
        timed_out = False
        if (self.hold is Hold.VELOCITY and self.target_time is not None
                and now - self.target_time > self.gains.timeout):
            self.hold = Hold.BRAKE
            self.position = None
            self.heading = None
            if self.altitude is None:
                self.altitude = float(nav_position[2])
            self.timeouts += 1
            timed_out = True
        if self.hold is Hold.TAKEOFF and self.takeoff_altitude is not None \
                and nav_position[2] >= self.takeoff_altitude - 0.1:
            self.hold = Hold.POSITION
            self.position = (float(nav_position[0]), float(nav_position[1]),
                             self.takeoff_altitude)
        return self._setpoint(nav_position, nav_velocity, on_ground), timed_out

    def brake(self, nav_position: np.ndarray, nav_velocity: np.ndarray,
              on_ground: bool) -> Setpoint:
        """BRAKE's setpoint: stop, then hold where stopped."""
        if self.hold not in (Hold.BRAKE, Hold.POSITION) or on_ground:
            self.hold = Hold.IDLE if on_ground else Hold.BRAKE
        return self._setpoint(nav_position, nav_velocity, on_ground)

    def land(self, nav_position: np.ndarray, nav_velocity: np.ndarray, home_z: float) -> Setpoint:
        """LAND's setpoint: stop and hold horizontally, descend (fast high, slow low)."""
        g = self.gains
        if self.hold not in (Hold.BRAKE, Hold.POSITION):
            self.hold = Hold.BRAKE
            self.position = None
        height = float(nav_position[2]) - home_z
        sink = g.speed_down if height > g.land_alt_low else g.land_speed
        horizontal = self._setpoint(nav_position, nav_velocity, False)
        return Setpoint((horizontal.velocity[0], horizontal.velocity[1], -sink), None,
                        self.heading)

    def _setpoint(self, pos: np.ndarray, vel: np.ndarray, on_ground: bool) -> Setpoint:
        g = self.gains
        if self.hold is Hold.IDLE:
            return Setpoint((0.0, 0.0, 0.0), None, None)
        if self.hold is Hold.TAKEOFF:
            return Setpoint((0.0, 0.0, 0.0), self.altitude, self.heading)
        if self.hold is Hold.VELOCITY:
            vx, vy, vz = self.velocity
            if on_ground and vz <= 0.0:
                return Setpoint((0.0, 0.0, 0.0), None, None)
            return Setpoint((vx, vy, vz), self.altitude, self.heading)
        if self.hold is Hold.BRAKE:
            if math.hypot(float(vel[0]), float(vel[1])) > STOPPED_MPS:
                return Setpoint((0.0, 0.0, 0.0), self.altitude, self.heading)
            self.hold = Hold.POSITION
            alt = self.altitude if self.altitude is not None else float(pos[2])
            self.position = (float(pos[0]), float(pos[1]), alt)
        assert self.position is not None
        dx = self.position[0] - float(pos[0])
        dy = self.position[1] - float(pos[1])
        dist = math.hypot(dx, dy)
        speed = min(g.pos_p * dist, g.wp_speed)
        k = speed / dist if dist > 1e-9 else 0.0
        return Setpoint((dx * k, dy * k, 0.0), self.position[2], self.heading)

    def stabilize(self, roll: float, pitch: float, throttle: float, yaw: float,
                  heading: float, dt: float) -> Setpoint:
        """STABILIZE's setpoint from normalized sticks in [-1, 1] (pitch +1 = pulse high =
        nose up = backwards; throttle 0 = mid-stick)."""
        g = self.gains
        forward, right = -pitch * g.wp_speed, roll * g.wp_speed
        c, s = math.cos(heading), math.sin(heading)
        vx = c * forward + s * right
        vy = s * forward - c * right
        vz = throttle * (g.pilot_speed_up if throttle > 0 else g.pilot_speed_down)
        target = heading - yaw * g.yaw_rate * dt if abs(yaw) > 0.05 else None
        return Setpoint((vx, vy, vz), None, target)

    def ground_timer(self, now: float, armed: bool, on_ground: bool) -> float:
        """Seconds the copter has been armed on the ground (0 in the air or disarmed)."""
        if not (armed and on_ground) or self.hold is Hold.TAKEOFF:
            self.ground_since = None
            return 0.0
        if self.ground_since is None:
            self.ground_since = now
        return now - self.ground_since
