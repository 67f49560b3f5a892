"""The rotor vibration on the IMU (sitl/vibration.py) against what its sources say.

Sampling as ArduPilot's SITL IMU does (libraries/AP_InertialSensor/AP_InertialSensor_SITL.cpp,
``generate_accel``: ``sin(phase x harmonic)`` per sensor sample, the phase advanced by
``rpm / 60 x 2 pi / sample rate``), the low-pass as ArduPilot's ``LowPassFilter2p``
(libraries/Filter/LowPassFilter2p.cpp, ``DigitalBiquadFilter::compute_params``)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from sitl.model_params import load_vehicle
from sitl.sensors import IMU, sensor_suite
from sitl.truth import Truth
from sitl.vehicle_params import IMUParams, VibrationParams
from sitl.vibration import LowPass2p, RotorVibration

JOKER = load_vehicle("configs/vehicles/maxi-joker.yaml")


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
    DC gain (b0 + b1 + b2 = 1 + a1 + a2), and -3 dB at the cutoff."""
    lp = LowPass2p(1000.0, 20.0)
    ohm = math.tan(math.pi / 50.0)
    c = 1.0 + math.sqrt(2.0) * ohm + ohm * ohm
    assert lp.b0 == pytest.approx(ohm * ohm / c)
    assert 4.0 * lp.b0 == pytest.approx(1.0 + lp.a1 + lp.a2)
    z = np.exp(-2j * math.pi * 20.0 / 1000.0)
    h = lp.b0 * (1 + z) ** 2 / (1 + lp.a1 * z + lp.a2 * z * z)
    assert abs(h) == pytest.approx(1.0 / math.sqrt(2.0), rel=1e-3)
    assert LowPass2p(1000.0, 0.0).apply((1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)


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
