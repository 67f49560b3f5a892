"""Closed-loop speed through the ESC (companion.ugv.speed)."""

from __future__ import annotations

import pytest

from companion.ugv.speed import SpeedControl, SpeedControlParams, throttle_pulse

ESC = (1000, 1500, 2000)


def test_feed_forward_is_speed_over_full_throttle_speed() -> None:
    sc = SpeedControl(SpeedControlParams(full_throttle_speed_mps=10.0, kp=0.0, ki=0.0))
    assert sc.update(2.0, 2.0, 0.05) == pytest.approx(0.2)


def test_integral_removes_a_steady_shortfall_and_is_bounded() -> None:
    p = SpeedControlParams(full_throttle_speed_mps=10.0, kp=0.0, ki=0.1, integral_limit=0.15)
    sc = SpeedControl(p)
    first = sc.update(2.0, 1.0, 0.1)
    for _ in range(1000):
        last = sc.update(2.0, 1.0, 0.1)
    assert first < last == pytest.approx(0.2 + 0.15)


def test_stop_brakes_while_rolling_easing_off_then_neutral() -> None:
    sc = SpeedControl(SpeedControlParams(brake_fraction=0.5, stopped_mps=0.3, brake_ramp_mps=1.0))
    assert sc.update(0.0, 2.0, 0.05) == -0.5
    assert sc.update(0.0, 0.5, 0.05) == pytest.approx(-0.25)
    assert sc.update(0.0, 0.1, 0.05) == 0.0
    assert sc.integral == 0.0


def test_never_reverses_for_a_forward_command_and_survives_nan() -> None:
    sc = SpeedControl(SpeedControlParams())
    assert sc.update(0.5, 5.0, 0.05) == 0.0
    assert sc.update(float("nan"), 1.0, 0.05) == 0.0


def test_throttle_pulse_starts_outside_the_esc_deadband() -> None:
    assert throttle_pulse(0.0, ESC, 25) == 1500
    assert throttle_pulse(1e-6, ESC, 25) == 1525
    assert throttle_pulse(1.0, ESC, 25) == 2000
    assert throttle_pulse(-1.0, ESC, 25) == 1000
    assert throttle_pulse(-0.5, ESC, 25) == 1500 - round(25 + 475 * 0.5)
    assert throttle_pulse(3.0, ESC, 25) == 2000


def test_params_are_validated() -> None:
    with pytest.raises(ValueError, match="full_throttle_speed_mps"):
        SpeedControlParams(full_throttle_speed_mps=0.0)
    with pytest.raises(ValueError, match="brake_fraction"):
        SpeedControlParams(brake_fraction=0.0)


def test_backing_up_brakes_a_forward_roll_first_then_reverses_to_the_speed():
    ctl = SpeedControl(SpeedControlParams())
    assert ctl.update(-0.5, 1.0, 0.05) < 0.0            # rolling forward: the brake
    assert ctl.integral == 0.0
    v = 0.0
    for _ in range(400):                                 # a first-order truck, 10 m/s at full
        u = ctl.update(-0.5, v, 0.05)
        assert -1.0 <= u <= 0.0
        v += (10.0 * u - v) * 0.05 / 0.3
    assert v == pytest.approx(-0.5, abs=0.05)
    assert ctl.integral < 0.0
    assert ctl.update(0.8, 0.0, 0.05) > 0.0 and ctl.integral > 0.0  # the backing wind-up went
