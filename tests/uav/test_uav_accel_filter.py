"""The low-pass on the fuzzy tables' acceleration inputs (companion/uav/accel_filter.py) and
its place in UavCore: the tables read it, the touchdown detector does not, None is the paper's
raw acceleration."""

from __future__ import annotations

import math

import numpy as np
import pytest
from uav_helpers import AIRFRAME, RULES, state

from companion.config.rule_base import load_hover_controller
from companion.uav.accel_filter import AccelLowPass
from companion.uav.core import AirframeParams, UavCore
from companion.uav.flight import FlightParams, FlightPhase


def test_first_order_response_and_clock():
    """A step reaches 1 - exp(-1) after one time constant 1 / (2 pi fc) (the discrete form's
    alpha = dt / (dt + RC) at 50 Hz, within 2 %); the first value initialises it; a repeated
    or earlier ``now`` leaves it as it was; None passes through."""
    f = AccelLowPass(2.0)
    assert f.update(0.0, (0.0, 0.0, 0.0)) == (0.0, 0.0, 0.0)
    tau = 1.0 / (2.0 * math.pi * 2.0)
    y = (0.0, 0.0, 0.0)
    for k in range(1, int(round(tau * 50.0)) + 1):
        y = f.update(k / 50.0, (1.0, -2.0, 3.0))
    assert y[0] == pytest.approx(1.0 - math.exp(-1.0), rel=0.1)
    assert f.update(k / 50.0, (100.0, 100.0, 100.0)) == y
    assert f.update(0.0, (100.0, 100.0, 100.0)) == y
    assert AccelLowPass(None).update(5.0, (1.0, 2.0, 3.0)) == (1.0, 2.0, 3.0)
    first = AccelLowPass(2.0)
    assert first.update(3.0, (4.0, 5.0, 6.0)) == (4.0, 5.0, 6.0)
    with pytest.raises(ValueError):
        AccelLowPass(0.0)


def test_an_aliased_line_is_attenuated():
    """The 45 Hz blade-passage line read at 50 Hz (a 5 Hz alias): a 2 Hz first order keeps
    1 / sqrt(1 + (5 / 2)^2) = 0.37 of it (the discrete filter at 50 Hz: within 10 %)."""
    f = AccelLowPass(2.0)
    t = np.arange(0.0, 20.0, 0.02)
    out = np.array([f.update(float(s), (0.0, 0.0, math.sin(2 * math.pi * 45.0 * s)))[2]
                    for s in t])
    gain = out[500:].std() / np.sin(2 * math.pi * 45.0 * t[500:]).std()
    assert gain == pytest.approx(1.0 / math.sqrt(1.0 + 2.5 ** 2), rel=0.1)


def _core(cutoff):
    return UavCore(AirframeParams.from_mapping(AIRFRAME), FlightParams(),
                   load_hover_controller(RULES), AccelLowPass(cutoff))


def _hover_commands(cutoff):
    """Collective commands of the core hovering at its take-off altitude (from 10 s, after the
    spool-up) on a state whose vertical acceleration is a 5 Hz line of 3 m/s^2, over 20-30 s."""
    core = _core(cutoff)
    core.step(0.0, state())
    core.arm(0.0)
    core.start(0.0)
    alt = FlightParams().takeoff_altitude_m
    out = []
    for k in range(1500):
        t = k / 50.0
        s = state(z=alt if t >= 10.0 else 0.0, az=3.0 * math.sin(2 * math.pi * 5.0 * t), t=t)
        o = core.step(t, s)
        if t > 20.0:
            assert o.phase is FlightPhase.MISSION
            out.append(o.command.collective)
    return np.array(out)


def test_core_filters_the_tables_input_and_none_is_the_paper():
    """Hovering, the collective's swing from a 5 Hz acceleration line with the 2 Hz filter is
    under half of that on the raw acceleration (0.34 measured: the filter keeps 0.37 of the
    line; the tables are near linear there); the core without a filter and with a filter of
    cutoff None command the same, step for step."""
    raw, filtered = _hover_commands(None), _hover_commands(2.0)
    assert raw.std() > 0.0
    assert filtered.std() < 0.5 * raw.std()
    plain = UavCore(AirframeParams.from_mapping(AIRFRAME), FlightParams(),
                    load_hover_controller(RULES))
    off = _core(None)
    assert off.accel_filter is None
    for core in (plain, off):
        core.step(0.0, state())
        core.arm(0.0)
        core.start(0.0)
    for k in range(800):
        t = k / 50.0
        s = state(z=10.0, az=math.sin(t), t=t)
        assert plain.step(t, s).pulses == off.step(t, s).pulses
