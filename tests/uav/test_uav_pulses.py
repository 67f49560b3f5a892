"""Eq 17 with the neutral (docs/equations.md) and its inverse."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.uav.pulses import Servo, normalized, pulse_width

S = Servo(1000.0, 1600.0, 2000.0)


@pytest.mark.parametrize("a, pw", [(0.0, 1600.0), (1.0, 2000.0), (-1.0, 1000.0), (0.5, 1800.0),
                                   (-0.5, 1300.0), (0.25, 1700.0), (-0.1, 1540.0)])
def test_eq17(a, pw):
    assert pulse_width(a, S) == pytest.approx(pw)
    assert normalized(pw, S) == pytest.approx(a)


@pytest.mark.parametrize("a, pw", [(1.5, 2000.0), (-7.0, 1000.0), (np.inf, 2000.0)])
def test_eq17_clips_the_command(a, pw):
    assert pulse_width(a, S) == pw


def test_inverse_clips_the_pulse_and_reversal():
    assert normalized(2500.0, S) == 1.0
    assert normalized(400.0, S) == -1.0
    r = Servo(1000.0, 1600.0, 2000.0, reversed=True)
    assert pulse_width(1.0, r) == 1000.0
    assert pulse_width(-0.5, r) == pytest.approx(1800.0)
    assert normalized(1000.0, r) == 1.0
    np.testing.assert_allclose(pulse_width(np.array([-1.0, 0.0, 1.0]), S), [1000, 1600, 2000])


def test_degenerate_side_and_validation():
    t = Servo(1000.0, 1000.0, 2000.0)
    assert pulse_width(-1.0, t) == 1000.0
    assert normalized(1000.0, t) == 0.0
    for bad in [(1000, 900, 2000), (2000, 1500, 1000), (1500, 1500, 1500)]:
        with pytest.raises(ValueError):
            Servo(*bad)


@given(st.floats(-1, 1), st.floats(800, 1400), st.floats(0, 1), st.floats(1600, 2200),
       st.booleans())
def test_round_trip_and_range(a, lo, f, hi, rev):
    s = Servo(lo, lo + f * (hi - lo), hi, rev)
    pw = pulse_width(a, s)
    assert lo - 1e-9 <= pw <= hi + 1e-9
    if 0.01 <= f <= 0.99:
        assert normalized(pw, s) == pytest.approx(a, abs=1e-9)
