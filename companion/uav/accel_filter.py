"""A first-order low-pass on the acceleration the fuzzy tables read (beyond the paper).

The hover controllers' acceleration inputs (:mod:`companion.uav.hover`) come from the
autopilot's SCALED_IMU at the loop rate. On a helicopter the IMU carries the rotors' vibration,
and what survives the autopilot's own 20 Hz IMU filter folds into the loop's band at the
message rate (the 45 Hz blade-passage line read at 50 Hz reads at 5 Hz): the collective table
turns it into a swing of about +-0.15 collective at a few hertz. :class:`AccelLowPass` filters
each axis at ``cutoff_hz`` before the tables see it, the form of ArduPilot's ``LowPassFilter``
(libraries/Filter/LowPassFilter.cpp, ``DigitalLPF::apply``: ``alpha = dt / (dt + 1 / (2 pi
fc))``, the same filter as the land detector's, :mod:`companion.uav.touchdown`). The default
2 Hz (``accel_filter_hz`` in the UAV config) is ArduCopter's cutoff on the measured vertical
acceleration's error in its throttle loop (libraries/AC_AttitudeControl/AC_PosControl.h,
``POSCONTROL_THROTTLE_CUTOFF_FREQ`` 2 Hz, Copter 3.3-3.5): it keeps 0.37 of a 5 Hz alias and
lags a 0.5 Hz manoeuvre by 14 deg. ``cutoff_hz`` None passes the samples through (the paper's
tables on the raw acceleration).

Clock-driven: the filter's step is the difference of the ``now`` it is given (no wall clock);
the first value initialises it, a step of zero or less leaves it where it is.
"""

from __future__ import annotations

import math

__all__ = ["AccelLowPass"]

Vec3 = tuple[float, float, float]


class AccelLowPass:
    """First-order low-pass of a 3-vector at ``cutoff_hz`` (module docstring); None: off."""

    def __init__(self, cutoff_hz: float | None) -> None:
        if cutoff_hz is not None and not cutoff_hz > 0.0:
            raise ValueError(f"cutoff_hz must be > 0 or None, got {cutoff_hz!r}")
        self.cutoff_hz = cutoff_hz
        self._rc = None if cutoff_hz is None else 1.0 / (2.0 * math.pi * cutoff_hz)
        self._t: float | None = None
        self._y: Vec3 = (0.0, 0.0, 0.0)

    @property
    def value(self) -> Vec3:
        """The filtered vector (zeros before the first update)."""
        return self._y

    def reset(self) -> None:
        """Forget the state: the next update initialises the filter."""
        self._t = None
        self._y = (0.0, 0.0, 0.0)

    def update(self, now: float, value: Vec3) -> Vec3:
        """Filter ``value`` (x, y, z) sampled at ``now`` (s); the filtered vector."""
        x, y, z = value
        if self._rc is None:
            self._y = (x, y, z)
            return self._y
        if self._t is None:
            self._t, self._y = now, (x, y, z)
            return self._y
        dt = now - self._t
        if dt <= 0.0:
            return self._y
        self._t = now
        k = dt / (dt + self._rc)
        fx, fy, fz = self._y
        self._y = (fx + k * (x - fx), fy + k * (y - fy), fz + k * (z - fz))
        return self._y
