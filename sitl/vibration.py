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
vibration is evaluated at the sensor's own rate ``sample_rate_hz`` (1 kHz, ArduPilot's default
IMU backend rate; 0 takes the IMU's readout rate), so a line above half that rate aliases as on
a real board. Each raw sample then goes through the autopilot's IMU low-pass, ArduPilot's
``LowPassFilter2p`` (libraries/Filter/LowPassFilter2p.cpp, ``DigitalBiquadFilter::
compute_params`` / ``apply``: a 2-pole Butterworth by the bilinear transform) at
``INS_ACCEL_FILTER`` / ``INS_GYRO_FILTER`` (20 Hz each, ArduPilot's Copter and heli defaults,
libraries/AP_InertialSensor/AP_InertialSensor.cpp ``DEFAULT_ACCEL_FILTER`` /
``DEFAULT_GYRO_FILTER``), run at the backend rate as ``AP_InertialSensor_Backend``'s
``_notify_new_accel_raw_sample`` does; the IMU reading at its rate is the latest filtered
sample (what ``AP_InertialSensor::get_accel`` hands the EKF and SCALED_IMU).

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
    """ArduPilot's ``LowPassFilter2p`` on three axes (libraries/Filter/LowPassFilter2p.cpp,
    ``DigitalBiquadFilter<T>::compute_params`` and ``apply``, direct form II): cutoff 0 passes
    the samples through. Starts at rest (the vibration is 0 before the rotor turns)."""

    def __init__(self, sample_hz: float, cutoff_hz: float) -> None:
        self.passthrough = not cutoff_hz > 0.0
        self._d1 = [0.0, 0.0, 0.0]
        self._d2 = [0.0, 0.0, 0.0]
        if self.passthrough:
            return
        ohm = math.tan(math.pi / (sample_hz / cutoff_hz))
        c = 1.0 + 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm
        self.b0 = ohm * ohm / c
        self.b1 = 2.0 * self.b0
        self.a1 = 2.0 * (ohm * ohm - 1.0) / c
        self.a2 = (1.0 - 2.0 * math.cos(math.pi / 4.0) * ohm + ohm * ohm) / c

    def apply(self, x: Vec3) -> Vec3:
        """One sample of each axis through the filter."""
        if self.passthrough:
            return x
        d1, d2 = self._d1, self._d2
        b0, b1, a1, a2 = self.b0, self.b1, self.a1, self.a2
        x0 = x[0] - d1[0] * a1 - d2[0] * a2
        x1 = x[1] - d1[1] * a1 - d2[1] * a2
        x2 = x[2] - d1[2] * a1 - d2[2] * a2
        out = (x0 * b0 + d1[0] * b1 + d2[0] * b0, x1 * b0 + d1[1] * b1 + d2[1] * b0,
               x2 * b0 + d1[2] * b1 + d2[2] * b0)
        self._d2 = d1
        self._d1 = [x0, x1, x2]
        return out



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
        phase = rng.uniform(0.0, TWO_PI, 2)
        #: the main and tail rotors' phasors exp(i phase)
        self._z = (complex(math.cos(phase[0]), math.sin(phase[0])),
                   complex(math.cos(phase[1]), math.sin(phase[1])))
        offsets = rng.uniform(0.0, TWO_PI, (len(_LINES), 6))
        #: per line: which phasor (main 1P, main 2P, tail 1P, tail 2P), and per output axis
        #: (accel x y z, gyro x y z) the coefficients of sin(psi), then of cos(psi):
        #: A cos(phi), A sin(phi) (A sin(psi + phi) = A cos(phi) sin(psi) + A sin(phi) cos(psi))
        self._lines = []
        for (src, harm, fa, fg), phi in zip(_LINES, offsets, strict=True):
            amp = (*getattr(p, fa), *getattr(p, fg))
            if not any(amp):
                continue
            coef = tuple(a * math.cos(f) for a, f in zip(amp, phi, strict=True)) + \
                tuple(a * math.sin(f) for a, f in zip(amp, phi, strict=True))
            self._lines.append((2 * src + harm - 1, coef))
        self._accel_lp = LowPass2p(self.sample_hz, p.accel_filter_hz)
        self._gyro_lp = LowPass2p(self.sample_hz, p.gyro_filter_hz)
        self._t: float | None = None
        self._rpm = 0.0
        self._next = 0.0
        self._out: tuple[Vec3, Vec3] = ((0.0, 0.0, 0.0), (0.0, 0.0, 0.0))

    def sample(self, now: float, rpm: float) -> tuple[Vec3, Vec3]:
        """The filtered (accel m/s^2, gyro rad/s) vibration at ``now``: every sensor sample
        due since the last call advances the rotors' phases at the mean of the two calls' head
        speeds (so the phase gained is the integral of a head speed linear between them) and
        passes through the low-pass; the latest is returned."""
        rpm = max(float(rpm), 0.0)
        if self._t is None:
            self._t, self._rpm, self._next = now, rpm, now
        n = int(math.floor((now + 1e-9 - self._next) / self._h)) + 1
        if n <= 0:
            return self._out
        mean = 0.5 * (self._rpm + rpm)
        d = TWO_PI / 60.0 * self._h * mean
        wm = complex(math.cos(d), math.sin(d))
        wt = complex(math.cos(d * self._gear), math.sin(d * self._gear))
        zm, zt = self._z
        scale = (mean / self._ref) ** 2
        lines = self._lines
        acc_lp, gyr_lp = self._accel_lp, self._gyro_lp
        acc = gyr = (0.0, 0.0, 0.0)
        for _ in range(n):
            zm *= wm
            zt *= wt
            z = (zm, zm * zm, zt, zt * zt)
            v0 = v1 = v2 = v3 = v4 = v5 = 0.0
            for k, c in lines:
                sn, cn = z[k].imag * scale, z[k].real * scale
                v0 += c[0] * sn + c[6] * cn
                v1 += c[1] * sn + c[7] * cn
                v2 += c[2] * sn + c[8] * cn
                v3 += c[3] * sn + c[9] * cn
                v4 += c[4] * sn + c[10] * cn
                v5 += c[5] * sn + c[11] * cn
            acc = acc_lp.apply((v0, v1, v2))
            gyr = gyr_lp.apply((v3, v4, v5))
        # keep the phasors on the unit circle (rounding drift over hours of samples)
        self._z = (zm / abs(zm), zt / abs(zt))
        self._out = (acc, gyr)
        self._next += n * self._h
        self._t, self._rpm = now, rpm
        return self._out

    def add(self, now: float, rpm: float, accel: Vec3, gyro: Vec3) -> tuple[Vec3, Vec3]:
        """``accel`` and ``gyro`` with the vibration at ``now`` added (the IMU's hook)."""
        (ax, ay, az), (gx, gy, gz) = self.sample(now, rpm)
        return ((accel[0] + ax, accel[1] + ay, accel[2] + az),
                (gyro[0] + gx, gyro[1] + gy, gyro[2] + gz))
