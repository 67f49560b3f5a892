"""Field vector -> Ackermann command (steering angle, speed) for an RC truck; pure numpy.

The formation field (docs/equations.md, "Total": ``v = v_form + v_avoid``) gives a direction and a
magnitude, not a speed. This module turns it into what a truck's autopilot takes:

* desired velocity ``v_d = speed_gain * v + feed_forward`` (ENU m/s; the feed-forward is the
  leader's broadcast velocity, so followers do not lag to the outer edge of the band);
* heading error ``err = wrap(atan2(v_d) - heading)`` (both CCW from east, "Frames and units");
* steering from pure-pursuit geometry: the arc through a point ``lookahead_m`` ahead in the
  desired direction has curvature ``k = 2 sin(err) / lookahead_m``, and a kinematic bicycle with
  wheelbase ``L`` follows it with the front wheels at ``atan(L k)``, clipped to ``max_steer_rad``
  (the turning radius of a steer angle ``delta`` is ``L / tan(delta)``);
* speed ``min(|v_d|, max_speed)`` times a turn factor ``max(floor, 1 - slow_turn (1 - cos err))``
  (``slow_turn = 1`` is ``cos err``, floored);
* a lateral-acceleration limit ``a_max`` (docs/equations.md, "Beyond the paper"): at speed
  ``v`` the bicycle's lateral acceleration is ``v^2 tan(delta) / L``. The commanded speed is
  slowed to ``sqrt(a_max L / tan|delta|)`` for the turn asked for, and the front-wheel angle
  is limited to ``atan(L a_max / v^2)`` with ``v`` the larger of that speed and the speed the
  truck is moving at (a truck slowing into a turn still rolls at its old speed): so a sharp
  turn is taken slowly instead of wide. Full lock is kept up to about 1.5 m/s for the E-Maxx
  at 4 m/s^2;
* a desired direction behind the truck (``|err| > behind_angle``): an Ackermann truck cannot turn in
  place, so it turns at full lock toward the target side at ``behind_speed_mps``; a target behind
  that asks for less than ``behind_min_mps`` is not looped to (the loop would carry the truck a
  turning circle away first, so a small correction behind a standing truck, between neighbours
  or around a landed leader, made it circle out of the band): with ``reverse_allowed`` the truck
  backs toward it, steering its rear by pursuit (and so gives way to a neighbour pushing it),
  otherwise it waits (stop, wheels straight); the core stops a truck rather than back toward
  a neighbour or close on an unheard one faster than it moved away (:func:`travel_limit`);
* a dead band with hysteresis: once ``|v_d| / speed_gain`` (the field's magnitude when there is no
  feed-forward) drops below ``dead_band`` the truck is *settled* and stops; it moves again only when
  the magnitude exceeds ``dead_band_exit``. The flag is returned in the command and passed back on
  the next call, so the function stays pure.

Sign conventions (docs/architecture.md, companion.ugv): ``steering_rad > 0`` turns right (clockwise
seen from above), which is ArduPilot Rover channel 1 high; ``speed_mps > 0`` is forward.

Every function takes one truck (``vector`` of shape (2,), scalar heading) or a batch (``(N, 2)``,
``(N,)``) and returns scalars or arrays to match, so the lockstep world can batch trucks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np

from companion.angles import wrap_pi
from companion.formation.field import REAL, scalar_xy

__all__ = [
    "DriveCommand",
    "DriveParams",
    "drive_command",
    "drive_one",
    "pulse_width",
    "pursuit_steering",
    "travel_limit",
    "steering_pulse",
    "to_rc_pulses",
    "to_velocity_target",
    "turning_radius",
]


@dataclass(frozen=True, slots=True)
class DriveParams:
    """Truck geometry, limits and the field-to-speed tuning.

    wheelbase_m      front-to-rear axle distance L (m)
    max_steer_rad    largest front-wheel angle either way (rad)
    max_speed_mps    forward speed limit (m/s)
    speed_gain       m/s per unit of field magnitude
    lookahead_m      pure-pursuit lookahead distance along the desired direction (m)
    slow_turn        how much of the speed a large heading error removes (0: none, 1: cos err)
    turn_speed_floor smallest fraction of the speed kept in a sharp turn
    dead_band        field magnitude below which a moving truck stops (settles)
    dead_band_exit   field magnitude above which a settled truck moves again (>= dead_band)
    behind_angle     heading error beyond which the target counts as behind the truck (rad)
    behind_speed_mps speed while turning at full lock toward a target behind (m/s)
    reverse_allowed  back toward a target behind that asks for less than ``behind_min_mps``
    behind_min_mps   desired speed below which a target behind is not looped to: backed
                     toward (``reverse_allowed``) or waited for (m/s; 0: always loop)
    max_lateral_accel_mps2  lateral-acceleration limit of the steering (m/s^2; inf: none,
                     the front wheels go to ``max_steer_rad`` at any speed)
    stop_clearance_m room kept beyond a neighbour's avoidance radius within which a truck
                     does not close on it (m; :func:`travel_limit`)
    """

    wheelbase_m: float = 0.335
    max_steer_rad: float = math.radians(30.0)
    max_speed_mps: float = 3.0
    speed_gain: float = 1.5
    lookahead_m: float = 1.2
    slow_turn: float = 1.0
    turn_speed_floor: float = 0.25
    dead_band: float = 0.05
    dead_band_exit: float = 0.15
    behind_angle: float = math.pi / 2
    behind_speed_mps: float = 0.6
    reverse_allowed: bool = False
    behind_min_mps: float = 0.0
    max_lateral_accel_mps2: float = 4.0
    stop_clearance_m: float = 1.0

    def __post_init__(self) -> None:
        positive = ("wheelbase_m", "max_steer_rad", "max_speed_mps", "speed_gain", "lookahead_m")
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"DriveParams.{name} must be > 0, got {getattr(self, name)}")
        if not self.max_steer_rad < math.pi / 2:
            raise ValueError(f"DriveParams.max_steer_rad must be < pi/2, got {self.max_steer_rad}")
        if not 0 <= self.slow_turn <= 1:
            raise ValueError(f"DriveParams.slow_turn must be in [0, 1], got {self.slow_turn}")
        if not 0 <= self.turn_speed_floor <= 1:
            raise ValueError(
                f"DriveParams.turn_speed_floor must be in [0, 1], got {self.turn_speed_floor}"
            )
        if not 0 <= self.dead_band <= self.dead_band_exit:
            raise ValueError(
                "DriveParams needs 0 <= dead_band <= dead_band_exit, got "
                f"{self.dead_band} and {self.dead_band_exit}"
            )
        if not 0 < self.behind_angle <= math.pi:
            raise ValueError(
                f"DriveParams.behind_angle must be in (0, pi], got {self.behind_angle}"
            )
        if not self.max_lateral_accel_mps2 > 0:
            raise ValueError(
                "DriveParams.max_lateral_accel_mps2 must be > 0 (inf: no limit), got "
                f"{self.max_lateral_accel_mps2}"
            )
        if not 0 <= self.behind_min_mps <= self.max_speed_mps:
            raise ValueError(
                "DriveParams.behind_min_mps must be in [0, max_speed_mps], got "
                f"{self.behind_min_mps}"
            )
        if not 0 < self.behind_speed_mps <= self.max_speed_mps:
            raise ValueError(
                "DriveParams.behind_speed_mps must be in (0, max_speed_mps], got "
                f"{self.behind_speed_mps}"
            )

    @property
    def min_turning_radius_m(self) -> float:
        """Tightest turn the truck can make: ``L / tan(max_steer)``."""
        return self.wheelbase_m / math.tan(self.max_steer_rad)

    def steer_limit(self, speed_mps: float) -> float:
        """Largest front-wheel angle (rad) at ``speed_mps``: ``max_steer_rad``, or less where
        the lateral acceleration ``v^2 tan(delta) / L`` would pass ``max_lateral_accel_mps2``."""
        v2 = speed_mps * speed_mps
        a = self.max_lateral_accel_mps2
        if v2 * math.tan(self.max_steer_rad) <= a * self.wheelbase_m:
            return self.max_steer_rad
        return math.atan(self.wheelbase_m * a / v2)


class DriveCommand(NamedTuple):
    """What the truck is told: front-wheel angle (+ = right, clockwise) and signed speed.

    ``settled`` is the dead-band state: pass it back to the next :func:`drive_command` call.
    For a batch every field is an array of shape (N,). Immutable; a named tuple because every
    control step makes one.
    """

    steering_rad: Any
    speed_mps: Any
    settled: Any = False

    @classmethod
    def stop(cls, settled: bool = False) -> DriveCommand:
        """Brake to a stop with the wheels straight."""
        return cls(0.0, 0.0, settled)


def turning_radius(steering_rad: Any, wheelbase_m: float) -> Any:
    """Kinematic-bicycle turning radius ``L / tan(|delta|)`` (inf for straight wheels)."""
    t = np.tan(np.abs(np.asarray(steering_rad, dtype=float)))
    with np.errstate(divide="ignore"):
        return np.where(t > 0, wheelbase_m / np.where(t > 0, t, 1.0), np.inf)


def pursuit_steering(err: Any, distance: Any, params: DriveParams) -> np.ndarray:
    """Pure pursuit: steering (+ = right) onto the arc through a point at bearing ``err``.

    ``err`` is the bearing of the point relative to the truck's heading, CCW positive; the arc's
    curvature is ``2 sin(err) / distance`` (CCW positive) and the bicycle's front-wheel angle for
    it is ``atan(L curvature)``, negated for the clockwise-positive steering convention and clipped
    to the maximum steer.
    """
    err = np.asarray(err, dtype=float)
    d = np.maximum(np.asarray(distance, dtype=float), 1e-6)
    curvature = 2.0 * np.sin(err) / d
    delta_ccw = np.arctan(params.wheelbase_m * curvature)
    return -np.clip(delta_ccw, -params.max_steer_rad, params.max_steer_rad)


def drive_command(
    vector: Any,
    heading: Any,
    params: DriveParams,
    feed_forward: Any = 0.0,
    settled: Any = False,
    lookahead_m: Any = None,
    moving_mps: Any = 0.0,
) -> DriveCommand:
    """Field vector (and feed-forward velocity) -> :class:`DriveCommand`.

    ``vector``: field vector(s) ``v`` of docs/equations.md "Total", shape (2,) or (N, 2).
    ``heading``: truck heading(s), rad CCW from east. ``feed_forward``: ENU velocity (m/s) added to
    ``speed_gain * v``, shape (2,) or (N, 2) or 0. ``settled``: the previous command's dead-band
    flag(s). ``lookahead_m`` overrides ``params.lookahead_m`` (a path follower passes its true
    distance to the pursued point). ``moving_mps``: the speed(s) the truck moves at now (m/s),
    for the lateral-acceleration limit. See the module docstring for the law.
    """
    scalar = _single_truck(vector, heading, feed_forward, settled, lookahead_m, moving_mps)
    if scalar is not None:
        return drive_one(*scalar[:7], params, scalar[7])
    v = np.asarray(vector, dtype=float)
    single = v.ndim == 1
    v = np.atleast_2d(v)
    n = v.shape[0]
    hdg = np.broadcast_to(np.asarray(heading, dtype=float), (n,))
    ff = np.broadcast_to(np.asarray(feed_forward, dtype=float), (n, 2))
    was_settled = np.broadcast_to(np.asarray(settled, dtype=bool), (n,))

    desired = params.speed_gain * v + ff
    speed_des = np.hypot(desired[:, 0], desired[:, 1])
    magnitude = speed_des / params.speed_gain
    now_settled = np.where(
        was_settled, magnitude <= params.dead_band_exit, magnitude < params.dead_band
    )

    bearing = np.arctan2(desired[:, 1], desired[:, 0])
    err = wrap_pi(bearing - hdg)
    speed_cap = np.minimum(speed_des, params.max_speed_mps)
    behind = np.abs(err) > params.behind_angle

    turn = np.maximum(params.turn_speed_floor, 1.0 - params.slow_turn * (1.0 - np.cos(err)))
    lookahead = params.lookahead_m if lookahead_m is None else lookahead_m
    steer = pursuit_steering(err, lookahead, params)
    speed = speed_cap * turn

    slow = np.minimum(speed_cap, params.behind_speed_mps)
    # Full lock toward the side the target is on (err > 0: left, i.e. negative steering).
    side = np.where(err >= 0, 1.0, -1.0)
    steer_behind = -side * params.max_steer_rad
    speed_behind = slow
    small = speed_des < params.behind_min_mps
    if params.reverse_allowed:
        # Backing up: the rear points along heading + pi; with v < 0 the bicycle's yaw rate is
        # v tan(delta_ccw) / L, so the steer that swings the rear toward the target is mirrored.
        err_rear = wrap_pi(err - np.pi)
        rear_turn = np.maximum(
            params.turn_speed_floor, 1.0 - params.slow_turn * (1.0 - np.cos(err_rear))
        )
        steer_behind = np.where(small, -pursuit_steering(err_rear, lookahead, params),
                                steer_behind)
        speed_behind = np.where(small, -slow * rear_turn, speed_behind)
        wait = np.zeros_like(behind)
    else:
        wait = behind & small
    steer = np.where(behind, np.where(wait, 0.0, steer_behind), steer)
    speed = np.where(behind, np.where(wait, 0.0, speed_behind), speed)
    if math.isfinite(params.max_lateral_accel_mps2):
        a_l = params.max_lateral_accel_mps2 * params.wheelbase_m
        tan = np.tan(np.abs(steer))
        with np.errstate(divide="ignore"):
            v_turn = np.sqrt(a_l / np.where(tan > 0, tan, 1.0))
        speed = np.where(tan > 0, np.sign(speed) * np.minimum(np.abs(speed), v_turn), speed)
        moving = np.broadcast_to(np.abs(np.asarray(moving_mps, dtype=float)), (n,))
        v = np.maximum(np.abs(speed), moving)
        limit = np.where(v * v * math.tan(params.max_steer_rad) <= a_l, params.max_steer_rad,
                         np.arctan(a_l / np.maximum(v * v, 1e-300)))
        steer = np.clip(steer, -limit, limit)

    steer = np.where(now_settled, 0.0, steer)
    speed = np.where(now_settled, 0.0, speed)
    if single:
        return DriveCommand(float(steer[0]), float(speed[0]), bool(now_settled[0]))
    return DriveCommand(steer, speed, now_settled.copy())


#: half-angle of the cone ahead of (or behind) a truck in which a neighbour stops it (rad)
TRAVEL_CONE = math.radians(60.0)


def travel_limit(x: float, y: float, heading: float, backing: bool, others: list,
                 radii: list, velocities: list | None = None) -> float:
    """The highest speed (m/s, >= 0; ``inf`` when nothing limits it) at which a truck at
    ``(x, y)`` facing ``heading`` (rad CCW from east) may move on without closing on a
    neighbour: one ``others[j]`` (``[x, y]``) within :data:`TRAVEL_CONE` of its direction of
    travel (the rear when ``backing``) and closer than ``radii[j]`` (m; the pair's avoidance
    radius plus the clearance kept) limits it to the speed at which the gap stays as it is,
    given the neighbour's velocity ``velocities[j]`` (``[vx, vy]`` m/s; None: all standing,
    so such a neighbour stops the truck).

    Beyond the paper (docs/equations.md, "never closing on an unheard neighbour"): the core
    keeps a truck from backing toward any neighbour it remembers (eq 15 pushes only as it comes
    near, and a standing neighbour, a stopped or restarting daemon, does not give way), and
    from closing on a neighbour silent for less than a radio burst, which the field does not
    avoid, faster than that neighbour was last heard moving away.
    """
    c, s = math.cos(heading), math.sin(heading)
    if backing:
        c, s = -c, -s
    if velocities is None:
        velocities = [(0.0, 0.0)] * len(others)
    cone = math.cos(TRAVEL_CONE)
    limit = math.inf
    for (ox, oy), radius, (vx, vy) in zip(others, radii, velocities, strict=True):
        dx, dy = ox - x, oy - y
        d = math.hypot(dx, dy)
        along = dx * c + dy * s
        if d < radius and along >= cone * d:
            away = (vx * dx + vy * dy) / d if d > 0.0 else 0.0
            limit = min(limit, max(0.0, away) * d / along if along > 0.0 else 0.0)
    return limit


def _single_truck(
    vector: Any, heading: Any, feed_forward: Any, settled: Any, lookahead_m: Any,
    moving_mps: Any,
) -> tuple[float, float, float, float, float, bool, float | None, float] | None:
    """The arguments of one truck as plain floats (the scalar fast path), or None for a batch."""
    v = scalar_xy(vector)
    if v is None or not isinstance(heading, REAL):
        return None
    if isinstance(feed_forward, REAL):
        ff = (float(feed_forward), float(feed_forward))
    else:
        ff = scalar_xy(feed_forward)
        if ff is None:
            return None
    if not isinstance(settled, bool | np.bool_):
        return None
    if lookahead_m is not None and not isinstance(lookahead_m, REAL):
        return None
    if not isinstance(moving_mps, REAL):
        return None
    la = None if lookahead_m is None else float(lookahead_m)
    return v[0], v[1], float(heading), ff[0], ff[1], bool(settled), la, float(moving_mps)


def _pursuit_one(err: float, distance: float, params: DriveParams) -> float:
    curvature = 2.0 * math.sin(err) / max(distance, 1e-6)
    delta_ccw = math.atan(params.wheelbase_m * curvature)
    m = params.max_steer_rad
    return -min(max(delta_ccw, -m), m)


def drive_one(
    vx: float,
    vy: float,
    heading: float,
    ffx: float,
    ffy: float,
    was_settled: bool,
    lookahead_m: float | None,
    params: DriveParams,
    moving_mps: float = 0.0,
) -> DriveCommand:
    """:func:`drive_command` for one truck in plain math: the same law, line for line.

    ``(vx, vy)`` the field vector, ``heading`` rad CCW from east, ``(ffx, ffy)`` the
    feed-forward velocity (m/s), ``was_settled`` the previous dead-band flag, ``lookahead_m``
    None for ``params.lookahead_m``, ``moving_mps`` the speed the truck moves at now (m/s, for
    the lateral-acceleration limit). For callers that already hold plain floats (the UGV core).
    """
    gain = params.speed_gain
    dx = gain * vx + ffx
    dy = gain * vy + ffy
    speed_des = math.hypot(dx, dy)
    magnitude = speed_des / gain
    if was_settled:
        now_settled = magnitude <= params.dead_band_exit
    else:
        now_settled = magnitude < params.dead_band
    if now_settled:
        return DriveCommand(0.0, 0.0, True)
    err = wrap_pi(math.atan2(dy, dx) - heading)
    speed_cap = min(speed_des, params.max_speed_mps)
    lookahead = params.lookahead_m if lookahead_m is None else lookahead_m
    if abs(err) > params.behind_angle:
        slow = min(speed_cap, params.behind_speed_mps)
        small = speed_des < params.behind_min_mps
        if params.reverse_allowed and small:
            err_rear = wrap_pi(err - math.pi)
            rear_turn = max(
                params.turn_speed_floor, 1.0 - params.slow_turn * (1.0 - math.cos(err_rear))
            )
            steer_rear = -_pursuit_one(err_rear, lookahead, params)
            return _lateral_limit(steer_rear, -slow * rear_turn, moving_mps, params)
        if small and not params.reverse_allowed:
            return DriveCommand(0.0, 0.0, False)
        side = 1.0 if err >= 0 else -1.0
        return _lateral_limit(-side * params.max_steer_rad, slow, moving_mps, params)
    turn = max(params.turn_speed_floor, 1.0 - params.slow_turn * (1.0 - math.cos(err)))
    return _lateral_limit(_pursuit_one(err, lookahead, params), speed_cap * turn, moving_mps,
                          params)


def _lateral_limit(steer: float, speed: float, moving_mps: float,
                   params: DriveParams) -> DriveCommand:
    """``(steer, speed)`` within ``params.max_lateral_accel_mps2``: the speed first slowed to
    what the angle allows, then the angle limited for the larger of that speed and
    ``moving_mps`` (docs/equations.md, "Beyond the paper")."""
    a = params.max_lateral_accel_mps2
    if a != math.inf and steer != 0.0:
        v_turn = math.sqrt(a * params.wheelbase_m / math.tan(abs(steer)))
        if abs(speed) > v_turn:
            speed = math.copysign(v_turn, speed)
        limit = params.steer_limit(max(abs(speed), abs(moving_mps)))
        steer = min(max(steer, -limit), limit)
    return DriveCommand(steer, speed, False)


def pulse_width(a: Any, servo: tuple[float, float, float]) -> Any:
    """Normalised command ``a`` in [-1, 1] -> pulse width (us), eq 17 with the neutral added.

    ``servo`` is ``(min, neutral, max)``: ``N + (Max - N) a`` for ``a >= 0`` and
    ``N + (N - Min) a`` for ``a < 0``, with ``a`` clipped first (docs/equations.md, eq 17).
    """
    lo, mid, hi = (float(x) for x in servo)
    if not lo <= mid <= hi:
        raise ValueError(f"servo range must be min <= neutral <= max, got {servo}")
    a = np.clip(np.asarray(a, dtype=float), -1.0, 1.0)
    return np.where(a >= 0, mid + (hi - mid) * a, mid + (mid - lo) * a)


def to_rc_pulses(
    cmd: DriveCommand,
    steering_servo: tuple[float, float, float],
    throttle_esc: tuple[float, float, float],
    max_speed: float,
    max_steer: float,
    *,
    steering_channel: int = 1,
    throttle_channel: int = 3,
    esc_deadband_us: float = 0.0,
) -> dict[int, Any]:
    """:class:`DriveCommand` -> RC_CHANNELS_OVERRIDE pulse widths ``{1: us, 3: us}``.

    Linear in ``steering / max_steer`` and ``speed / max_speed`` about each channel's neutral
    (:func:`pulse_width`): ArduPilot Rover channel 1 steering (min = full left, max = full right,
    so +steering = right = high) and channel 3 throttle (neutral = stop, max = full forward,
    min = full reverse). ``esc_deadband_us`` compensates an ESC's neutral band: a non-zero speed
    starts just outside it (``neutral +- deadband``) and the rest of the range stays linear, so slow
    commands still move the truck; zero speed stays at neutral. Single commands give ints; batches
    give int arrays.
    """
    if not max_speed > 0 or not max_steer > 0:
        raise ValueError(f"max_speed and max_steer must be > 0, got {max_speed}, {max_steer}")
    if isinstance(cmd.steering_rad, REAL) and isinstance(cmd.speed_mps, REAL):
        return _rc_pulses_one(cmd, steering_servo, throttle_esc, max_speed, max_steer,
                              steering_channel, throttle_channel, esc_deadband_us)
    steer = pulse_width(np.asarray(cmd.steering_rad, dtype=float) / max_steer, steering_servo)
    a = np.clip(np.asarray(cmd.speed_mps, dtype=float) / max_speed, -1.0, 1.0)
    if esc_deadband_us > 0:
        lo, mid, hi = (float(x) for x in throttle_esc)
        span = np.where(a >= 0, hi - mid, mid - lo)
        frac = np.clip(esc_deadband_us / np.maximum(span, 1e-9), 0.0, 1.0)
        a = np.where(a == 0, 0.0, np.sign(a) * (frac + (1.0 - frac) * np.abs(a)))
    throttle = pulse_width(a, throttle_esc)
    steer = np.rint(steer).astype(int)
    throttle = np.rint(throttle).astype(int)
    if steer.ndim == 0:
        return {steering_channel: int(steer), throttle_channel: int(throttle)}
    return {steering_channel: steer, throttle_channel: throttle}


def steering_pulse(steering_rad: float, servo: tuple[float, float, float], max_steer: float,
                   deadband_us: float = 0.0) -> int:
    """The steering channel of :func:`to_rc_pulses` for one command (us, an int): eq 17 about
    the servo's neutral, for a node that sets the throttle itself (:mod:`companion.ugv.speed`).
    ``deadband_us`` steps over the autopilot's input dead zone (ArduPilot Rover's RC1_DZ): a
    non-zero steering starts just outside ``neutral +- deadband_us`` and the rest of the range
    stays linear, as the throttle's ``esc_deadband_us`` does."""
    if not max_steer > 0:
        raise ValueError(f"max_steer must be > 0, got {max_steer}")
    a = float(steering_rad) / max_steer
    if deadband_us > 0 and a != 0.0:
        lo, mid, hi = (float(x) for x in servo)
        a = min(max(a, -1.0), 1.0)
        span = hi - mid if a > 0 else mid - lo
        start = min(deadband_us, span)
        return int(round(mid + math.copysign(start + (span - start) * abs(a), a)))
    return int(round(_pulse_one(a, servo)))


def _pulse_one(a: float, servo: tuple[float, float, float]) -> float:
    """:func:`pulse_width` of one float, in plain math."""
    lo, mid, hi = servo
    lo, mid, hi = float(lo), float(mid), float(hi)
    if not lo <= mid <= hi:
        raise ValueError(f"servo range must be min <= neutral <= max, got {servo}")
    a = min(max(a, -1.0), 1.0)
    return mid + (hi - mid) * a if a >= 0 else mid + (mid - lo) * a


def _rc_pulses_one(
    cmd: DriveCommand,
    steering_servo: tuple[float, float, float],
    throttle_esc: tuple[float, float, float],
    max_speed: float,
    max_steer: float,
    steering_channel: int,
    throttle_channel: int,
    esc_deadband_us: float,
) -> dict[int, Any]:
    """:func:`to_rc_pulses` of one command in plain math (same formulas, ints out)."""
    steer = _pulse_one(float(cmd.steering_rad) / max_steer, steering_servo)
    a = min(max(float(cmd.speed_mps) / max_speed, -1.0), 1.0)
    if esc_deadband_us > 0:
        lo, mid, hi = (float(x) for x in throttle_esc)
        span = hi - mid if a >= 0 else mid - lo
        frac = min(max(esc_deadband_us / max(span, 1e-9), 0.0), 1.0)
        a = 0.0 if a == 0 else math.copysign(frac + (1.0 - frac) * abs(a), a)
    throttle = _pulse_one(a, throttle_esc)
    return {steering_channel: int(round(steer)), throttle_channel: int(round(throttle))}


def to_velocity_target(cmd: DriveCommand, heading: Any) -> tuple[Any, Any, Any]:
    """:class:`DriveCommand` -> ``(v_east, v_north, yaw)`` for SET_POSITION_TARGET_LOCAL_NED.

    The velocity points where the front wheels point, ``heading - steering_rad`` (CCW from east;
    +steering is clockwise), with the command's signed speed; ``yaw`` is that direction, CCW from
    east in ENU. The link layer converts to NED (north, east, down; yaw clockwise from north).
    """
    direction = wrap_pi(np.asarray(heading, dtype=float) - np.asarray(cmd.steering_rad))
    speed = np.asarray(cmd.speed_mps, dtype=float)
    ve = speed * np.cos(direction)
    vn = speed * np.sin(direction)
    if direction.ndim == 0:
        return float(ve), float(vn), float(direction)
    return ve, vn, direction
