"""Traxxas E-Maxx class Ackermann truck: kinematic bicycle model driven by servo pulse widths.

Inputs (ArduPilot Rover channel map, ``docs/architecture.md``):

* channel 1, steering: 1000 us full left, 1500 centre, 2000 us full right. The normalized
  position ``s = (pw - 1500) / 500`` commands the front-wheel angle ``delta_cmd = s * max_steer``
  (``+delta`` = turn right = clockwise seen from above); the servo slews towards it at most at
  ``steer_rate_deg_s``.
* channel 3, ESC: 1500 us stop, 2000 us full forward, 1000 us full reverse, with a neutral
  deadband of ``esc_deadband_us`` either side of 1500 and the command rescaled beyond it to
  ``u`` in [-1, 1].

Longitudinal dynamics (speed ``v`` along body x, m/s, signed):

* ``u > 0``: first-order approach to ``u * max_speed_fwd_mps`` with time constant
  ``speed_tau_s``, the acceleration clipped to ``[-brake_decel, +max_accel]``;
* ``u = 0`` (neutral): the ESC's drag brake plus rolling resistance,
  ``dv/dt = -(coast_decel * sign(v) + v / coast_tau)``, which stops the truck in finite time
  (from 3 m/s in 0.8 s, from 8 m/s in 1.4 s with the defaults);
* ``u < 0`` while rolling forward (``v > stop_speed_mps``): a hobby ESC brakes first,
  ``dv/dt = -brake_decel * |u|`` down to standstill; then it reverses (first-order towards
  ``u * max_speed_rev_mps``), at once, or only after the stick has been back to neutral when
  ``reverse_requires_neutral`` (the Traxxas "double tap").

Lateral kinematics (bicycle model, no slip, reference point the rear-axle midpoint so that the
path radius is exactly ``R = L / tan(delta)``): ``d(phi)/dt = -v tan(delta) / L`` (heading CCW
from east, hence the sign) limited to ``lateral_accel_max / |v|``, i.e. the tyres saturate and
the truck understeers above that lateral acceleration. With the defaults (L = 0.335 m,
8 m/s^2), the full-lock radius 0.58 m is reached up to 2.2 m/s.

Reference: Rajamani, *Vehicle Dynamics and Control*, 2nd ed., sec. 2.2 (kinematic bicycle);
ArduPilot ``libraries/SITL/SIM_Rover.cpp`` for the structure of a servo-driven rover SITL.

Truth conventions (``sitl.truth.Truth``): ENU position of the rear-axle midpoint on the ground
plane z = 0, roll = pitch = 0, ``angular_rate`` body FRD (p, q, r) so ``r = -d(heading)/dt``
(r > 0 turning right, as MAVLink ATTITUDE.yawspeed).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from sitl.truth import Truth
from sitl.vehicle_params import RoverParams

__all__ = ["Rover"]

_MAX_SUBSTEP_S = 0.01
#: relative slack on the substep limit (a step computed as a difference of simulated times may
#: exceed it in the last bit: still one substep)
_SUBSTEP_SLACK = 1e-9


class Rover:
    """One simulated truck. ``step(dt, pulses)`` advances it; ``truth`` is its true state.

    ``position`` is the initial ENU position (m; z is ignored, the ground plane is z = 0),
    ``heading`` the initial heading (rad CCW from east). ``rng`` is accepted for the uniform model
    constructor signature and unused: the rover's physics has no random part.
    """

    def __init__(self, params: RoverParams, position: Any = (0.0, 0.0, 0.0),
                 heading: float = 0.0, rng: np.random.Generator | None = None) -> None:
        self.params = params
        p = params
        self._x = float(position[0])
        self._y = float(position[1])
        self._phi = float(heading)
        self._v = 0.0
        self._delta = 0.0
        self._omega = 0.0
        self._a_long = 0.0
        self._a_lat = 0.0
        self._steer_pw = 1500.0
        self._thr_pw = 1500.0
        self._brake_latch = False
        self._ch_steer = p.steering_channel
        self._ch_thr = p.throttle_channel
        self._max_steer = math.radians(p.max_steer_deg)
        self._steer_rate = math.radians(p.steer_rate_deg_s)
        self._db = p.esc_deadband_us
        #: the commands of the current pulses (recomputed when a pulse changes)
        self._delta_cmd = self._steer_command()
        self._u = self._throttle_command()
        self._time = 0.0
        self._truth = Truth()
        self._dirty = True
        #: the substep length of ``_speed_gain`` and the ESC's first-order gain over it
        self._gain_dt = -1.0
        self._speed_gain = 0.0

    # ---------------------------------------------------------------------------------------

    @property
    def time(self) -> float:
        """Simulated seconds since construction."""
        return self._time

    @property
    def steering_angle(self) -> float:
        """Current front-wheel angle, rad, + = right."""
        return self._delta

    @property
    def truth(self) -> Truth:
        """The true state. The same object is refreshed in place on each access after a step;
        copy it (``copy.deepcopy``) to keep a snapshot."""
        if self._dirty:
            t = self._truth
            c = math.cos(self._phi)
            s = math.sin(self._phi)
            v = self._v
            t.position[0] = self._x
            t.position[1] = self._y
            t.position[2] = 0.0
            t.velocity[0] = v * c
            t.velocity[1] = v * s
            t.velocity[2] = 0.0
            t.acceleration[0] = self._a_long * c - self._a_lat * s
            t.acceleration[1] = self._a_long * s + self._a_lat * c
            t.acceleration[2] = 0.0
            t.roll = 0.0
            t.pitch = 0.0
            t.heading = math.atan2(s, c)
            t.angular_rate[0] = 0.0
            t.angular_rate[1] = 0.0
            t.angular_rate[2] = -self._omega
            t.on_ground = True
            t.crashed = False
            t.rotor_rpm = 0.0
            t.speed = v
            self._dirty = False
        return self._truth

    # ---------------------------------------------------------------------------------------

    def _throttle_command(self) -> float:
        """ESC pulse -> normalized command u in [-1, 1], 0 inside the neutral deadband."""
        off = self._thr_pw - 1500.0
        mag = abs(off) - self._db
        if mag <= 0.0:
            return 0.0
        u = mag / (500.0 - self._db)
        if u > 1.0:
            u = 1.0
        return u if off > 0.0 else -u

    def _esc_gain(self, dt: float) -> float:
        """``1 - exp(-dt / speed_tau_s)``: the fraction of the speed error closed in ``dt``."""
        if dt != self._gain_dt:
            self._gain_dt = dt
            self._speed_gain = 1.0 - math.exp(-dt / self.params.speed_tau_s)
        return self._speed_gain

    def _longitudinal(self, u: float, dt: float) -> None:
        """Advance the speed by dt under ESC command u (see the module docstring)."""
        p = self.params
        v = self._v
        if u == 0.0:
            self._brake_latch = False
            sgn = 1.0 if v > 0.0 else (-1.0 if v < 0.0 else 0.0)
            a = -(p.coast_decel_mps2 * sgn + v / p.coast_tau_s)
            v_new = v + a * dt
            if v_new * v <= 0.0:
                v_new = 0.0
        elif u > 0.0:
            self._brake_latch = False
            target = u * p.max_speed_fwd_mps
            a = (target - v) * self._esc_gain(dt) / dt
            lo, hi = -p.brake_decel_mps2, p.max_accel_mps2
            a = lo if a < lo else (hi if a > hi else a)
            v_new = v + a * dt
        else:
            if v > p.stop_speed_mps:
                self._brake_latch = True
            if self._brake_latch:
                a = -p.brake_decel_mps2 * (-u)
                v_new = v + a * dt
                if v_new <= 0.0:
                    v_new = 0.0
                    if not p.reverse_requires_neutral:
                        self._brake_latch = False
            else:
                target = u * p.max_speed_rev_mps
                a = (target - v) * self._esc_gain(dt) / dt
                lo, hi = -p.max_accel_mps2, p.brake_decel_mps2
                a = lo if a < lo else (hi if a > hi else a)
                v_new = v + a * dt
        self._a_long = (v_new - v) / dt
        self._v = v_new

    def _steer_command(self) -> float:
        """Steering pulse -> commanded front-wheel angle, rad (+ = right)."""
        s = (self._steer_pw - 1500.0) / 500.0
        s = min(max(s, -1.0), 1.0)
        return s * self._max_steer

    def _substep(self, dt: float) -> None:
        p = self.params
        # Steering servo with rate limit.
        err = self._delta_cmd - self._delta
        lim = self._steer_rate * dt
        self._delta += lim if err > lim else (-lim if err < -lim else err)
        v0 = self._v
        self._longitudinal(self._u, dt)
        v = 0.5 * (v0 + self._v)
        # Kinematic bicycle yaw rate, saturated by tyre grip.
        omega = -v * math.tan(self._delta) / p.wheelbase_m
        av = abs(v)
        if av > 1e-9:
            lim_w = p.lateral_accel_max_mps2 / av
            omega = lim_w if omega > lim_w else (-lim_w if omega < -lim_w else omega)
        phi_mid = self._phi + 0.5 * omega * dt
        self._x += v * math.cos(phi_mid) * dt
        self._y += v * math.sin(phi_mid) * dt
        phi = self._phi + omega * dt
        if phi > math.pi:
            phi -= 2.0 * math.pi
        elif phi < -math.pi:
            phi += 2.0 * math.pi
        self._phi = phi
        self._omega = omega
        self._a_lat = self._v * omega

    def step(self, dt: float, pulses: Mapping[int, int]) -> None:
        """Advance by ``dt`` seconds with servo pulse widths (us) by 1-based channel.

        Channels absent from ``pulses`` keep their last value (steering and throttle both start
        at 1500 us: centred and stopped). Steps longer than 10 ms are split into substeps.
        """
        if dt <= 0.0:
            if dt < 0.0:
                raise ValueError(f"dt must be >= 0, got {dt}")
            return
        pw = pulses.get(self._ch_steer)
        if pw is not None and pw != self._steer_pw:
            self._steer_pw = float(pw)
            self._delta_cmd = self._steer_command()
        pw = pulses.get(self._ch_thr)
        if pw is not None and pw != self._thr_pw:
            self._thr_pw = float(pw)
            self._u = self._throttle_command()
        if dt <= _MAX_SUBSTEP_S * (1.0 + _SUBSTEP_SLACK):
            self._substep(dt)
        else:
            n = math.ceil(dt / _MAX_SUBSTEP_S - _SUBSTEP_SLACK)
            h = dt / n
            for _ in range(n):
                self._substep(h)
        self._time += dt
        self._dirty = True
