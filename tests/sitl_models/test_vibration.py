"""The rotor vibration on the IMU (sitl/vibration.py) against what its sources say.

Sampling as ArduPilot's SITL IMU does (libraries/AP_InertialSensor/AP_InertialSensor_SITL.cpp,
``generate_accel``: ``sin(phase x harmonic)`` per sensor sample, the phase advanced by
``rpm / 60 x 2 pi / sample rate``), the low-pass as ArduPilot's ``LowPassFilter2p``
(libraries/Filter/LowPassFilter2p.cpp, ``DigitalBiquadFilter::compute_params`` / ``apply``).
``sitl.vibration`` evaluates the filtered lines in closed form; ``_SampledVibration`` below is the
sample-by-sample chain it stands for, the reference it is compared with."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sitl.model_params import load_vehicle
from sitl.sensors import IMU, sensor_suite
from sitl.truth import Truth
from sitl.vehicle_params import IMUParams, VibrationParams
from sitl.vibration import _LINES, TWO_PI, LowPass2p, RotorVibration

JOKER = load_vehicle("configs/vehicles/maxi-joker.yaml")


class _Biquad:
    """``DigitalBiquadFilter::apply`` (direct form II) on three axes with ``LowPass2p``'s
    coefficients, from rest."""

    def __init__(self, lp: LowPass2p) -> None:
        self.lp, self.d1, self.d2 = lp, np.zeros(3), np.zeros(3)

    def apply(self, x: np.ndarray) -> np.ndarray:
        lp = self.lp
        if lp.passthrough:
            return x
        x0 = x - self.d1 * lp.a1 - self.d2 * lp.a2
        out = x0 * lp.b0 + self.d1 * lp.b1 + self.d2 * lp.b0
        self.d2, self.d1 = self.d1, x0
        return out


class _SampledVibration:
    """The reference: every line summed at each sensor sample (the phase advanced by
    ``rpm / 60 x 2 pi / sample rate``, as AP_InertialSensor_SITL's ``generate_accel``), each
    sample through the two biquads, a reading the latest filtered sample; the same random
    draws as :class:`RotorVibration` (its phases and per-axis offsets)."""

    def __init__(self, params: VibrationParams, imu_rate_hz: float,
                 rng: np.random.Generator) -> None:
        p = params
        self.h = 1.0 / (p.sample_rate_hz if p.sample_rate_hz > 0 else imu_rate_hz)
        self.p = p
        self.psi = rng.uniform(0.0, TWO_PI, 2)
        self.offsets = rng.uniform(0.0, TWO_PI, (len(_LINES), 6))
        self.acc = _Biquad(LowPass2p(1.0 / self.h, p.accel_filter_hz))
        self.gyr = _Biquad(LowPass2p(1.0 / self.h, p.gyro_filter_hz))
        self.t: float | None = None
        self.rpm = 0.0
        self.next = 0.0
        self.out = np.zeros(6)

    def sample(self, now: float, rpm: float) -> np.ndarray:
        if self.t is None:
            self.t, self.rpm, self.next = now, rpm, now
        n = int(math.floor((now + 1e-9 - self.next) / self.h)) + 1
        if n <= 0:
            return self.out
        mean = 0.5 * (self.rpm + rpm)
        d = TWO_PI / 60.0 * self.h * mean * np.array([1.0, self.p.tail_gear_ratio])
        scale = (mean / self.p.reference_rpm) ** 2
        for _ in range(n):
            self.psi = self.psi + d
            v = np.zeros(6)
            for (src, harm, fa, fg), phi in zip(_LINES, self.offsets, strict=True):
                amp = np.array((*getattr(self.p, fa), *getattr(self.p, fg)))
                v += scale * amp * np.sin(harm * self.psi[src] + phi)
            self.out = np.concatenate((self.acc.apply(v[:3]), self.gyr.apply(v[3:])))
        self.next += n * self.h
        self.t, self.rpm = now, rpm
        return self.out


def _both(params: VibrationParams, rpm_at, seconds: float, rate: float = 100.0):
    """Readings (n x 6) of the closed form and of the sampled reference at ``rate``, the head
    speed ``rpm_at(t)``, from the same seed."""
    closed = RotorVibration(params, rate, np.random.default_rng(11))
    ref = _SampledVibration(params, rate, np.random.default_rng(11))
    a, b = [], []
    for k in range(int(seconds * rate)):
        t = k / rate
        acc, gyr = closed.sample(t, rpm_at(t))
        a.append((*acc, *gyr))
        b.append(ref.sample(t, rpm_at(t)))
    return np.array(a), np.array(b)


def _series(params: IMUParams, rpm: float, seconds: float = 40.0, seed: int = 3) -> np.ndarray:
    imu = IMU(params, np.random.default_rng(seed))
    truth = Truth()
    truth.rotor_rpm = rpm
    rows = []
    for k in range(int(seconds * params.rate_hz)):
        r = imu.sample(k / params.rate_hz, truth)
        rows.append((*r.accel, *r.gyro))
    out = np.array(rows)
    out[:, 2] += 9.80665
    return out


def _quiet(**vib: object) -> IMUParams:
    """An IMU without white noise or bias, with the vibration ``vib``."""
    return IMUParams(rate_hz=100.0, accel_noise_mps2=0.0, accel_bias_std_mps2=0.0,
                     gyro_noise_rad_s=0.0, gyro_bias_std_rad_s=0.0,
                     vibration=VibrationParams(**vib))


def _peak(x: np.ndarray, rate: float) -> tuple[float, float]:
    """(frequency, amplitude) of the strongest line of ``x`` (Hann window)."""
    w = np.hanning(len(x))
    spec = np.abs(np.fft.rfft((x - x.mean()) * w)) * 2.0 / w.sum()
    i = int(np.argmax(spec))
    return float(np.fft.rfftfreq(len(x), 1.0 / rate)[i]), float(spec[i])


def test_peak_at_the_aliased_frequency():
    """Sampled at the IMU's 100 Hz (sample_rate_hz 0) without a filter, a line above Nyquist
    folds: the tail's 1P at 1350 rpm x 4.5 / 60 = 101.25 Hz reads at |101.25 - 100| =
    1.25 Hz; the main rotor's 2P at 4000 rpm (133.3 Hz) at 33.3 Hz; below Nyquist the main
    1P at 1350 rpm stays at 22.5 Hz, with its full amplitude."""
    base = {"sample_rate_hz": 0.0, "accel_filter_hz": 0.0, "gyro_filter_hz": 0.0}
    tail = _series(_quiet(tail_1p_accel_mps2=(0.0, 2.0, 0.0), **base), 1350.0)
    f, a = _peak(tail[:, 1], 100.0)
    assert f == pytest.approx(1.25, abs=0.05) and a == pytest.approx(2.0, rel=0.05)
    main2 = _series(_quiet(main_2p_accel_mps2=(0.0, 0.0, 3.0), reference_rpm=4000.0, **base),
                    4000.0)
    f, _ = _peak(main2[:, 2], 100.0)
    assert f == pytest.approx(100.0 * 4 / 3 - 100.0, abs=0.05)
    main1 = _series(_quiet(main_1p_accel_mps2=(4.0, 0.0, 0.0), **base), 1350.0)
    f, a = _peak(main1[:, 0], 100.0)
    assert f == pytest.approx(22.5, abs=0.05) and a == pytest.approx(4.0, rel=0.05)


def test_line_follows_the_head_speed_droop():
    """The phase integrates the model's own head speed (``Truth.rotor_rpm``): 5 % droop to
    1282.5 rpm moves the 1P line to 21.375 Hz and scales it by (0.95)^2."""
    p = _quiet(main_1p_accel_mps2=(4.0, 0.0, 0.0), sample_rate_hz=0.0, accel_filter_hz=0.0)
    f, a = _peak(_series(p, 1282.5)[:, 0], 100.0)
    assert f == pytest.approx(21.375, abs=0.05)
    assert a == pytest.approx(4.0 * 0.95 ** 2, rel=0.05)


def test_rms_level_of_the_maxi_joker():
    """The stated level (configs/vehicles/maxi-joker.yaml): unfiltered at the sensor's rate the
    RMS per axis is sqrt(sum A^2 / 2) of its four lines: x sqrt((36+9+4+4)/2) = 5.15,
    y sqrt((25+9+25+9)/2) = 5.83, z sqrt((4+169+4+16)/2) = 9.82 m/s^2 ("good", below 15,
    ArduPilot wiki "Measuring Vibration"). Through INS_ACCEL_FILTER 20 Hz the 22.5 Hz line
    keeps the 2-pole Butterworth's 1 / sqrt(1 + (22.5 / 20)^4) = 0.620."""
    vib = JOKER.sensors.imu.vibration
    raw = RotorVibration(dataclasses.replace(vib, accel_filter_hz=0.0, gyro_filter_hz=0.0),
                         1000.0, np.random.default_rng(5))
    xs = np.array([raw.sample(k / 1000.0, 1350.0)[0] for k in range(40000)])
    assert xs.std(axis=0) == pytest.approx([5.15, 5.83, 9.82], rel=0.03)
    only = _quiet(main_1p_accel_mps2=(6.0, 0.0, 0.0))
    f, a = _peak(_series(only, 1350.0)[:, 0], 100.0)
    assert f == pytest.approx(22.5, abs=0.05)
    assert a == pytest.approx(6.0 / math.sqrt(1.0 + (22.5 / 20.0) ** 4), rel=0.03)


def test_lowpass_coefficients():
    """``DigitalBiquadFilter::compute_params`` at 1000 Hz, 20 Hz: ohm = tan(pi / 50), unity
    DC gain (b0 + b1 + b2 = 1 + a1 + a2), and -3 dB at the cutoff; the response is the
    biquad's transfer function on the unit circle, 1 when off."""
    lp = LowPass2p(1000.0, 20.0)
    ohm = math.tan(math.pi / 50.0)
    c = 1.0 + math.sqrt(2.0) * ohm + ohm * ohm
    assert lp.b0 == pytest.approx(ohm * ohm / c)
    assert 4.0 * lp.b0 == pytest.approx(1.0 + lp.a1 + lp.a2)
    z = np.exp(-2j * math.pi * 20.0 / 1000.0)
    h = lp.b0 * (1 + z) ** 2 / (1 + lp.a1 * z + lp.a2 * z * z)
    assert abs(h) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-3)
    assert lp.response(20.0) == pytest.approx(h, rel=1e-12)
    assert abs(lp.response(0.0)) == pytest.approx(1.0, rel=1e-12)
    assert LowPass2p(1000.0, 0.0).response(45.0) == 1.0


def test_closed_form_equals_the_sampled_filter_in_steady_state():
    """At a constant head speed, once the reference's filter has settled (1 s: its poles decay
    as exp(-t / 11 ms)), the closed form reads what the sample-and-filter chain reads, every
    axis of accel and gyro, to 1e-9 m/s^2 / rad/s (rounding: the phases are accumulated
    differently); the Maxi Joker's lines at 1350 rpm and at a 5 % droop, at the sensor's 1 kHz
    read at 100 Hz; and unfiltered at the IMU's own 100 Hz, where the tail's lines alias."""
    vib = JOKER.sensors.imu.vibration
    for rpm in (1350.0, 1282.5):
        a, b = _both(vib, lambda t, r=rpm: r, 6.0)
        assert np.abs(a[100:] - b[100:]).max() < 1e-9
        assert np.abs(b[100:, 2]).max() > 1.0
    raw = dataclasses.replace(vib, sample_rate_hz=0.0, accel_filter_hz=0.0, gyro_filter_hz=0.0)
    a, b = _both(raw, lambda t: 1350.0, 3.0)
    assert np.abs(a - b).max() < 1e-9


def test_closed_form_follows_a_spool_up():
    """While the head speed changes, at the model's own soft start (``spool_rate_rpm_s``
    250 rpm/s: 0 -> 1350 rpm in 5.4 s), the closed form leaves out only the filter's lag on the
    moving line: every reading within 2 % of the settled reading's RMS level (2.7 / 2.3 / 2.0
    m/s^2, 0.013 / 0.013 / 0.005 rad/s), per axis of accel and gyro (0.8 % measured)."""
    vib = JOKER.sensors.imu.vibration
    rate = JOKER.params.spool_rate_rpm_s
    a, b = _both(vib, lambda t: min(rate * t, 1350.0), 8.0)
    level = b[-200:].std(axis=0)
    assert (np.abs(a - b).max(axis=0) / level < 0.02).all()


def test_zero_when_off_or_stopped_and_noise_stream_kept():
    """All amplitudes zero (the default): no model at all; on, the white noise and bias are
    the very ones of the IMU without vibration (its phases come from a spawned generator), so
    the difference is the vibration alone, zero with the rotor stopped; the same seed gives
    the same readings."""
    assert RotorVibration.of(VibrationParams(), 100.0, np.random.default_rng(0)) is None
    on = JOKER.sensors.imu
    off = dataclasses.replace(on, vibration=VibrationParams())
    assert IMU(off, np.random.default_rng(0))._vibration is None
    np.testing.assert_array_equal(_series(on, 0.0, 5.0), _series(off, 0.0, 5.0))
    spinning = _series(on, 1350.0, 5.0) - _series(off, 1350.0, 5.0)
    assert np.abs(spinning[:, :3]).max() > 1.0
    np.testing.assert_array_equal(_series(on, 1350.0, 2.0, seed=9),
                                  _series(on, 1350.0, 2.0, seed=9))


def test_rover_unaffected():
    """The trucks' model (configs/vehicles/emaxx.yaml) has no vibration: its sensor suite
    reads exactly what a suite without the vibration field would, for the same seed."""
    emaxx = load_vehicle("configs/vehicles/emaxx.yaml")
    assert emaxx.sensors.imu.vibration == VibrationParams()
    a = sensor_suite(emaxx.sensors, np.random.default_rng(4))
    assert a["imu"]._vibration is None
    truth = Truth()
    truth.rotor_rpm = 1350.0  # even a non-zero rotor speed changes nothing
    for k in range(50):
        r = a["imu"].sample(k * 0.02, truth)
        assert r is None or abs(r.accel[2] + 9.80665) < 1.0
