"""Linear throttle ramps of configured length (paper section 3)."""

from __future__ import annotations

import numpy as np
import pytest

from companion.uav.throttle import ThrottleRamp

R = ThrottleRamp(idle_us=1000.0, flight_us=1800.0, spool_up_s=8.0, spool_down_s=4.0)


def test_start_up_ramp_is_linear_and_of_the_configured_length():
    t = np.linspace(0, 8, 33)
    v = np.array([R.up(100.0 + ti, 100.0) for ti in t])
    np.testing.assert_allclose(v, 1000 + 100 * t)
    assert R.up(99.0, 100.0) == 1000.0
    assert R.up(108.0, 100.0) == 1800.0
    assert R.up(150.0, 100.0) == 1800.0
    assert not R.up_complete(107.999, 100.0)
    assert R.up_complete(108.0, 100.0)


def test_shut_down_ramp_is_linear_and_of_the_configured_length():
    t = np.linspace(0, 4, 17)
    v = np.array([R.down(5.0 + ti, 5.0) for ti in t])
    np.testing.assert_allclose(v, 1800 - 200 * t)
    assert R.down(20.0, 5.0) == 1000.0
    assert R.down_duration() == 4.0
    assert not R.down_complete(8.99, 5.0) and R.down_complete(9.0, 5.0)


def test_shut_down_from_part_way_keeps_the_slope():
    assert R.down_duration(1400.0) == pytest.approx(2.0)
    assert R.down(1.0, 0.0, 1400.0) == pytest.approx(1200.0)
    assert R.down_complete(2.0, 0.0, 1400.0)


def test_validation():
    with pytest.raises(ValueError):
        ThrottleRamp(1500, 1500, 1, 1)
    with pytest.raises(ValueError):
        ThrottleRamp(1000, 1500, 0, 1)
