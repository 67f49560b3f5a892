"""Rotor-driven IMU vibration, sampled and low-passed as a flight controller's IMU front end.

:class:`RotorVibration` adds to a vehicle's IMU readings (``sitl.sensors.IMU``, one hook) the
vibration a helicopter's rotors shake its flight controller with: sinusoids at the main rotor's
1P (once per revolution: mass and track imbalance) and 2P (the two-bladed head's blade passage),
and at the tail rotor's 1P and 2P, the tail turning ``tail_gear_ratio`` times the head. The
head speed is the model's own (``Truth.rotor_rpm``, with its governor droop under load), so the
lines move as the rotor slows; phases are integrated from it, each line's axes at fixed phase
offsets drawn from the seed. Amplitudes (:class:`~sitl.vehicle_params.VibrationParams`, per
vehicle model, per body axis) hold at ``reference_rpm`` and scale with ``(rpm / reference)^2``
(an imbalance force ``m e Omega^2``): nothing with the rotor stopped.

Sampling follows ArduPilot's SITL IMU (libraries/AP_InertialSensor/AP_InertialSensor_SITL.cpp,
``generate_accel`` / ``generate_gyro``: at each sensor sample, for each motor and harmonic of
``SIM_VIB_MOT_HMNC``, ``sin(phase x harmonic)`` times the noise level, the phase advanced by
``rpm / 60 x 2 pi / sample rate``; ``SIM_VIB_FREQ_X/Y/Z`` a fixed-frequency version): the
vibration is defined at the sensor's own rate ``sample_rate_hz`` (1 kHz, ArduPilot's default
IMU backend rate; 0 takes the IMU's readout rate), so a line above half that rate aliases as on
a real board. Each raw sample goes through the autopilot's IMU low-pass, ArduPilot's
``LowPassFilter2p`` (libraries/Filter/LowPassFilter2p.cpp, ``DigitalBiquadFilter::
compute_params`` / ``apply``: a 2-pole Butterworth by the bilinear transform) at
``INS_ACCEL_FILTER`` / ``INS_GYRO_FILTER`` (20 Hz each, ArduPilot's Copter and heli defaults,
libraries/AP_InertialSensor/AP_InertialSensor.cpp ``DEFAULT_ACCEL_FILTER`` /
``DEFAULT_GYRO_FILTER``), run at the backend rate as ``AP_InertialSensor_Backend``'s
``_notify_new_accel_raw_sample`` does; the IMU reading at its rate is the latest filtered
sample (what ``AP_InertialSensor::get_accel`` hands the EKF and SCALED_IMU).

That chain is evaluated in closed form, not sample by sample: the biquad is linear, so its
steady output for a sampled sinusoid is the same sinusoid at the same sample times, scaled by
``|H|`` and shifted by ``arg H``, ``H`` the digital filter's frequency response at the line's
frequency and the sensor's sample rate (:meth:`LowPass2p.response`; a line above half the
sample rate is scaled by the response at its own frequency, which is the response at its alias,
so the sampling's folding is kept). Each reading is that output at the latest sensor sample due
by the read time, its phase integrated from the head speed sample by sample as the sampled
chain did; the frequency in ``H`` is the line's over the last read interval. What this leaves
out is the filter's transient after a change of head speed (its poles decay with an 11 ms time
constant at 20 Hz): the head speed moves over seconds (spool-up, the governor's droop), so the
sampled chain sits on its steady output too (tests/sitl_models/test_vibration.py compares the
two).

Simplified: the low-pass acts on the vibration only, the rigid-body signal and the white noise
reach the reading unfiltered (the filter's ~11 ms delay at low frequency is not modelled); no
harmonic notch (``INS_HNTCH_*``); ArduPilot SITL's 12 % random frequency smear is not applied
(the lines move with the head speed's own changes); the vibration does not clip the sensor.
Deterministic: the only random draws are the phases, from a generator spawned from the IMU's.
"""

from __future__ import annotations

import math

import numpy as np

from sitl.vehicle_params import VibrationParams

__all__ = ["LowPass2p", "RotorVibration"]

TWO_PI = 2.0 * math.pi
Vec3 = tuple[float, float, float]
#: (source, harmonic, accel field, gyro field): main rotor 0, tail rotor 1
_LINES = ((0, 1, "main_1p_accel_mps2", "main_1p_gyro_rad_s"),
          (0, 2, "main_2p_accel_mps2", "main_2p_gyro_rad_s"),
          (1, 1, "tail_1p_accel_mps2", "tail_1p_gyro_rad_s"),
          (1, 2, "tail_2p_accel_mps2", "tail_2p_gyro_rad_s"))


class LowPass2p:
    """ArduPilot's ``LowPassFilter2p`` (libraries/Filter/LowPassFilter2p.cpp,
    ``DigitalBiquadFilter<T>::compute_params``: a 2-pole Butterworth by the bilinear transform,
    ``b2 = b0``) at ``sample_hz``, as its frequency response: cutoff 0 passes the samples
    through (a response of 1)."""

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        self.sample_hz = float(sample_hz)
        self.passthrough = not cutoff_hz > 0.0
        if self.passthrough:
            self.b0 = 1.0
            self.b1 = self.a1 = self.a2 = 0.0
            return
        ohm = math.tan(math.pi / (sample_hz / cutoff_hz))
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c

    def response(self, freq_hz: float) -> complex:
        """``H(e^{j w})`` at ``freq_hz``, ``w = 2 pi freq_hz / sample_hz``: the factor by which
        the filter's steady output scales and shifts a sampled sinusoid of that frequency
        (``b0 (1 + z^-1)^2 / (1 + a1 z^-1 + a2 z^-2)``, the difference equation of
        ``DigitalBiquadFilter::apply``), aliasing above half the sample rate included."""
        if self.passthrough:
            return 1.0 + 0.0j
        w = TWO_PI * freq_hz / self.sample_hz
        q = complex(math.cos(w), -math.sin(w))
        return self.b0 * (1.0 + q) * (1.0 + q) / (1.0 + self.a1 * q + self.a2 * q * q)


class RotorVibration:
    """The vibration of one vehicle's IMU (module docstring); :meth:`of` gives None when all
    amplitudes are zero."""

    @classmethod
    def of(cls, params: VibrationParams, imu_rate_hz: float,
           rng: np.random.Generator) -> RotorVibration | None:
        """The model of ``params``, its phases from a generator spawned from ``rng`` (so the
        IMU's own noise stream is the one it would be without vibration), or None when off."""
        if not any(any(getattr(params, f)) for _, _, fa, fg in _LINES for f in (fa, fg)):
            return None
        return cls(params, imu_rate_hz, rng.spawn(1)[0])

    def __init__(self, params: VibrationParams, imu_rate_hz: float,
                 rng: np.random.Generator) -> None:
        p = params
        self.sample_hz = float(p.sample_rate_hz) if p.sample_rate_hz > 0 else float(imu_rate_hz)
        self._h = 1.0 / self.sample_hz
        self._ref = float(p.reference_rpm)
        self._gear = float(p.tail_gear_ratio)
        #: the main and tail rotors' phases (rad, in [0, 2 pi))
        self._psi = tuple(float(v) for v in rng.uniform(0.0, TWO_PI, 2))
        offsets = rng.uniform(0.0, TWO_PI, (len(_LINES), 6))
        #: per line: its rotor (0 main, 1 tail), harmonic, and per output axis (accel x y z,
        #: gyro x y z) the coefficients of sin(psi), then of cos(psi): A cos(phi), A sin(phi)
        #: (A sin(psi + phi) = A cos(phi) sin(psi) + A sin(phi) cos(psi))
        self._lines = []
        for (src, harm, fa, fg), phi in zip(_LINES, offsets, strict=True):
            amp = (*getattr(p, fa), *getattr(p, fg))
            if not any(amp):
                continue
            coef = tuple(a * math.cos(f) for a, f in zip(amp, phi, strict=True)) + \
                tuple(a * math.sin(f) for a, f in zip(amp, phi, strict=True))
            self._lines.append((src, harm, coef))
        self._accel_lp = LowPass2p(self.sample_hz, p.accel_filter_hz)
        self._gyro_lp = LowPass2p(self.sample_hz, p.gyro_filter_hz)
        self._same_lp = p.accel_filter_hz == p.gyro_filter_hz
        self._t: float | None = None
        self._rpm = 0.0
        self._next = 0.0
        self._out: tuple[Vec3, Vec3] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def sample(self, now: float, rpm: float) -> tuple[Vec3, Vec3]:
        """The filtered (accel m/s^2, gyro rad/s) vibration at the latest sensor sample due by
        ``now``: the ``n`` samples due since the last call advance the rotors' phases by ``n``
        steps at the mean of the two calls' head speeds (the phase gained is the integral of a
        head speed linear between them); each line at that phase is scaled and shifted by the
        low-pass's response at the line's frequency at that mean (:meth:`LowPass2p.response`),
        the filter's steady output for the sampled sinusoid. With no sample due, the last
        value."""
        rpm = max(float(rpm), 0.0)
        if self._t is None:
            self._t, self._rpm, self._next = now, rpm, now
        n = int(math.floor((now + 1e-9 - self._next) / self._h)) + 1
        if n <= 0:
            return self._out
        mean = 0.5 * (self._rpm + rpm)
        d = TWO_PI / 60.0 * self._h * mean
        pm = (self._psi[0] + n * d) % TWO_PI
        pt = (self._psi[1] + n * d * self._gear) % TWO_PI
        self._psi = (pm, pt)
        self._next += n * self._h
        self._t, self._rpm = now, rpm
        if mean == 0.0:
            self._out = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))
            return self._out
        zm, zt = complex(math.cos(pm), math.sin(pm)), complex(math.cos(pt), math.sin(pt))
        z = ((zm, zm * zm), (zt, zt * zt))
        hz = (mean / 60.0, mean * self._gear / 60.0)
        scale = (mean / self._ref) ** 2
        acc_lp, gyr_lp, same = self._accel_lp, self._gyro_lp, self._same_lp
        v0 = v1 = v2 = v3 = v4 = v5 = 0.0
        for src, harm, c in self._lines:
            f = harm * hz[src]
            zk = z[src][harm - 1] * scale
            ua = acc_lp.response(f) * zk
            ug = ua if same else gyr_lp.response(f) * zk
            v0 += c[0] * ua.imag + c[6] * ua.real
            v1 += c[1] * ua.imag + c[7] * ua.real
            v2 += c[2] * ua.imag + c[8] * ua.real
            v3 += c[3] * ug.imag + c[9] * ug.real
            v4 += c[4] * ug.imag + c[10] * ug.real
            v5 += c[5] * ug.imag + c[11] * ug.real
        self._out = ((v0, v1, v2), (v3, v4, v5))
        return self._out

    def add(self, now: float, rpm: float, accel: Vec3, gyro: Vec3) -> tuple[Vec3, Vec3]:
        """``accel`` and ``gyro`` with the vibration at ``now`` added (the IMU's hook)."""
        (ax, ay, az), (gx, gy, gz) = self.sample(now, rpm)
        return ((accel[0] + ax, accel[1] + ay, accel[2] + az),
                (gyro[0] + gx, gyro[1] + gy, gyro[2] + gz))
