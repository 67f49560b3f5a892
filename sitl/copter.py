"""Notional position-controlled UAV: a multirotor together with its autopilot's inner loops.

The paper's convoy simulation (section 4) flew notional UAVs; forty full helicopter models flown
by the fuzzy controllers cost too much in lockstep. This model stands for an airframe whose
autopilot (ArduCopter in GUIDED, or ArduPilot heli in GUIDED) already closes the attitude,
thrust and velocity loops: the emulated autopilot (:class:`sitl.autopilot.SimVehicle`, kind
``copter``) gives it setpoints, never servo pulses.

Interface (used by ``SimVehicle``)::

    copter.set_motors(True)                            # armed: motors spin, thrust available
    copter.set_velocity_target(v_enu, altitude=None, heading=None)
    copter.step(dt, pulses)                            # pulses are ignored (contract shape)
    copter.truth                                       # sitl.truth.Truth

Dynamics of one step ``h`` (ENU, velocity ``v``, target ``v*``):

* horizontal: P velocity loop on ground velocity with a disturbance estimate ``d_hat``,
  ``a_cmd = (v* - v) / velocity_tau_s - d_hat``, its norm limited to ``max_accel_mps2``;
  ``|v*|`` is limited to ``max_speed_mps``. Without wind this is a first-order response with
  time constant ``velocity_tau_s``;
* vertical: with ``altitude`` given, altitude hold: ``v*_z = (altitude - z) / altitude_tau_s``;
  ``v*_z`` is limited to ``[-max_descent_mps, max_climb_mps]`` and followed by a P loop with
  time constant ``velocity_tau_s``, limited to ``max_vertical_accel_mps2``;
* wind (:mod:`sitl.wind`): the loops feed forward their own still-air drag, not the air's
  motion, so the air's velocity ``w`` adds ``d = wind_coupling_per_s * w``. The loop learns it
  as an integrator would, ``d(d_hat)/dt = (d - d_hat) / velocity_i_tau_s`` (held while the
  command saturates), so a steady wind is trimmed out horizontally (vertically it offsets the
  altitude hold slightly) and gusts make the vehicle drift until the loop catches up;
* motors off in the air: free fall with drag toward the air's velocity;
* heading: turns toward ``heading`` at ``yaw_rate_max_deg_s`` (holds it when None);
* attitude: roll and pitch are the thrust vector's tilt for the commanded acceleration (a
  multirotor tilts to accelerate), so the IMU's specific force is consistent;
* ground contact at z = 0: resting on the ground (``on_ground``) until the motors run and the
  vertical command climbs; a touchdown faster than ``crash_vertical_speed_mps`` is a crash
  (``crashed``; the vehicle stays where it hit).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

from companion.angles import wrap_pi
from sitl.truth import Truth
from sitl.vehicle_params import CopterParams
from sitl.wind import WindField

__all__ = ["Copter"]

G = 9.80665


class Copter:
    """One notional position-controlled UAV (module docstring).

    ``position`` ENU metres (z <= 0 starts on the ground, z > 0 in the air, hovering with the
    motors on), ``heading`` rad CCW from east. ``wind``: the world's
    :class:`sitl.wind.WindField`, sampled at the UAV's position and time every step; without it
    the UAV has a field of its own from ``params.wind`` seeded by ``rng``.
    """

    def __init__(self, params: CopterParams, position: Any = (0.0, 0.0, 0.0),
                 heading: float = 0.0, rng: np.random.Generator | None = None,
                 wind: WindField | None = None) -> None:
        self.params = p = params
        self.wind = wind if wind is not None else WindField(params.wind, rng)
        self._x, self._y = float(position[0]), float(position[1])
        self._z = max(float(position[2]) if len(position) > 2 else 0.0, 0.0)
        self._vx = self._vy = self._vz = 0.0
        self._ax = self._ay = self._az = 0.0
        self._ix = self._iy = 0.0
        self._heading = float(heading)
        self._yaw_rate = 0.0
        self.on_ground = self._z <= 0.0
        self.motors = not self.on_ground
        self.crashed = False
        self._target = (0.0, 0.0, 0.0)
        self._target_alt: float | None = None if self.on_ground else self._z
        self._target_heading: float | None = None
        self._kv = 1.0 / p.velocity_tau_s
        self._ki = 1.0 / p.velocity_i_tau_s
        self._yaw_max = math.radians(p.yaw_rate_max_deg_s)
        self._time = 0.0
        self._truth = Truth()
        self._dirty = True

    # ---------------------------------------------------------------------------- commands

    def set_motors(self, on: bool) -> None:
        """Motors running (armed) or stopped. Stopping resets the loops' integrators."""
        self.motors = bool(on)
        if not self.motors:
            self._ix = self._iy = 0.0

    def set_velocity_target(self, velocity_enu: Any, altitude: float | None = None,
                            heading: float | None = None) -> None:
        """Velocity setpoint (ENU m/s); with ``altitude`` (m, ENU z) the vertical component is
        replaced by the altitude hold; ``heading`` (rad CCW from east) or None to hold yaw."""
        p = self.params
        vx, vy = float(velocity_enu[0]), float(velocity_enu[1])
        vz = float(velocity_enu[2]) if len(velocity_enu) > 2 else 0.0
        speed = math.hypot(vx, vy)
        if speed > p.max_speed_mps:
            k = p.max_speed_mps / speed
            vx, vy = vx * k, vy * k
        self._target = (vx, vy, min(max(vz, -p.max_descent_mps), p.max_climb_mps))
        self._target_alt = None if altitude is None else float(altitude)
        self._target_heading = None if heading is None else float(heading)

    # ---------------------------------------------------------------------------- state

    @property
    def time(self) -> float:
        """Simulated seconds since construction."""
        return self._time

    @property
    def truth(self) -> Truth:
        """The true state (the same object, refreshed in place after each step)."""
        if self._dirty:
            self._fill_truth()
            self._dirty = False
        return self._truth

    def _fill_truth(self) -> None:
        t = self._truth
        t.position[0], t.position[1], t.position[2] = self._x, self._y, self._z
        t.velocity[0], t.velocity[1], t.velocity[2] = self._vx, self._vy, self._vz
        t.acceleration[0], t.acceleration[1], t.acceleration[2] = self._ax, self._ay, self._az
        h = self._heading
        c, s = math.cos(h), math.sin(h)
        if self.on_ground or self.crashed:
            t.roll = t.pitch = 0.0
        else:
            up = max(G + self._az, 0.1 * G)
            forward = c * self._ax + s * self._ay
            right = s * self._ax - c * self._ay
            t.pitch = -math.atan2(forward, up)
            t.roll = math.atan2(right, up)
        t.heading = h
        t.angular_rate[0] = t.angular_rate[1] = 0.0
        t.angular_rate[2] = -self._yaw_rate
        t.on_ground = self.on_ground
        t.crashed = self.crashed
        t.rotor_rpm = self.params.motor_rpm if self.motors and not self.crashed else 0.0
        t.speed = c * self._vx + s * self._vy

    # ---------------------------------------------------------------------------- physics

    def step(self, dt: float, pulses: Mapping[int, int] | None = None) -> None:
        """Advance ``dt`` seconds. ``pulses`` is accepted for the model protocol and ignored:
        the autopilot commands this model with :meth:`set_velocity_target`."""
        h = float(dt)
        if h <= 0.0:
            return
        t = self._time
        self._time = t + h
        self._dirty = True
        if self.crashed:
            self._vx = self._vy = self._vz = self._ax = self._ay = self._az = 0.0
            self._yaw_rate = 0.0
            return
        p = self.params
        we, wn, wu = self.wind.at(self._x, self._y, t)
        kw = p.wind_coupling_per_s
        if self.motors:
            dx, dy = kw * we, kw * wn
            ax, ay, az = self._controlled_acceleration(h, dx, dy)
            climbing = az > 0.0
            ax += dx
            ay += dy
            az += kw * wu
        else:
            climbing = False
            ax = kw * (we - self._vx)
            ay = kw * (wn - self._vy)
            az = kw * (wu - self._vz) - G
        if self.on_ground:
            if not climbing:
                self._rest()
                return
            self.on_ground = False
        self._vx += ax * h
        self._vy += ay * h
        self._vz += az * h
        self._x += self._vx * h
        self._y += self._vy * h
        self._z += self._vz * h
        self._ax, self._ay, self._az = ax, ay, az
        self._turn(h)
        if self._z <= 0.0:
            self._touchdown()

    def _controlled_acceleration(self, h: float, dx: float,
                                 dy: float) -> tuple[float, float, float]:
        p = self.params
        tx, ty, tz = self._target
        if self._target_alt is not None:
            tz = (self._target_alt - self._z) / p.altitude_tau_s
            tz = min(max(tz, -p.max_descent_mps), p.max_climb_mps)
        ax = self._kv * (tx - self._vx) - self._ix
        ay = self._kv * (ty - self._vy) - self._iy
        amax = p.max_accel_mps2
        norm = math.hypot(ax, ay)
        if norm > amax:
            k = amax / norm
            ax, ay = ax * k, ay * k
        else:
            k = min(h * self._ki, 1.0)
            self._ix += k * (dx - self._ix)
            self._iy += k * (dy - self._iy)
        az = self._kv * (tz - self._vz)
        azmax = p.max_vertical_accel_mps2
        return ax, ay, min(max(az, -azmax), azmax)

    def _turn(self, h: float) -> None:
        target = self._target_heading
        if target is None:
            self._yaw_rate = 0.0
            return
        err = wrap_pi(target - self._heading)
        step = min(abs(err), self._yaw_max * h)
        self._yaw_rate = math.copysign(step / h, err)
        self._heading = wrap_pi(self._heading + math.copysign(step, err))

    def _rest(self) -> None:
        self._z = 0.0
        self._vx = self._vy = self._vz = 0.0
        self._ax = self._ay = self._az = 0.0
        self._ix = self._iy = 0.0
        self._yaw_rate = 0.0

    def _touchdown(self) -> None:
        if -self._vz > self.params.crash_vertical_speed_mps:
            self.crashed = True
        self.on_ground = True
        self._rest()
