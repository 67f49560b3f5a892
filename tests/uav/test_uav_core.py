"""UavCore: channel map, guards and servo limits under random inputs (the pulses stay valid)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from uav_helpers import AIRFRAME, make_core, state

from companion.uav import ccpm
from companion.uav.core import AirframeParams, Channels
from companion.uav.flight import GROUND_PHASES, FlightPhase, Waypoint
from companion.uav.pulses import normalized

P = FlightPhase
AF = AirframeParams.from_mapping(AIRFRAME)
LIMITS = {**{ch: s for ch, s in zip(AF.channels.swash, AF.swash_servos, strict=True)},
          AF.channels.tail: AF.tail_servo, AF.channels.throttle: AF.throttle_servo}


def swash_command(pulses):
    """(roll, pitch, collective) back from the swash pulses, as the simulator reads them."""
    a = [normalized(pulses[ch], s) for ch, s in zip(AF.channels.swash, AF.swash_servos,
                                                    strict=True)]
    return ccpm.unmix(a, AF.azimuths_deg)


def test_disarmed_outputs():
    out = make_core().step(0.0, state())
    assert set(out.pulses) == {1, 2, 3, 4, 8}
    assert out.phase is P.DISARMED and out.pulses[8] == 1000
    assert (out.pulses[1], out.pulses[2], out.pulses[3]) == (1000, 2000, 1000)   # 2 reversed
    assert out.pulses[4] == 1500
    assert all(isinstance(v, int) for v in out.pulses.values())


def test_spool_up_keeps_collective_minimum_until_the_ramp_is_complete():
    core = make_core()
    core.step(0.0, state())
    core.arm(0.0)
    assert core.start(0.0)
    for t in np.arange(0.0, 10.0, 0.5):
        out = core.step(float(t), state(x=5.0, z=-2.0, heading=1.0, roll=0.2))  # big errors
        assert out.phase is P.SPOOL_UP
        assert out.pulses[8] == round(1000 + 75 * t)
        r, p, c = swash_command(out.pulses)
        assert c == pytest.approx(-1.0) and r == pytest.approx(0, abs=1e-9)
        assert p == pytest.approx(0, abs=1e-9) and out.pulses[4] == 1500
    out = core.step(10.0, state())
    assert out.phase is P.TAKEOFF and out.pulses[8] == 1750


def test_takeoff_collective_rises_from_minimum_and_hover_is_neutral():
    core = make_core()
    core.step(0.0, state())
    core.arm(0.0)
    core.start(0.0)
    core.step(10.0, state())
    caps = []
    for t in (10.0, 10.5, 11.0, 12.0):
        out = core.step(t, state(z=-5.0))        # large climb demand
        caps.append(out.command.collective)
        assert swash_command(out.pulses)[2] == pytest.approx(out.command.collective, abs=2e-3)
    assert caps == pytest.approx([-1.0, -0.75, -0.5, 0.0])
    core.step(20.0, state(z=10.0))
    out = core.step(20.1, state(z=10.0))
    assert out.phase is P.MISSION
    assert out.pulses[1] == 1533 and out.pulses[2] == 1530 and out.pulses[3] == 1536
    assert out.pulses[4] == 1500


def test_channel_map_and_validation():
    af = AirframeParams.from_mapping({**AIRFRAME, "channels": {"swash": [5, 6, 7], "tail": 9,
                                                               "throttle": 3}})
    assert af.channels == Channels((5, 6, 7), 9, 3)
    with pytest.raises(ValueError):
        Channels((1, 2, 3), 3, 8)
    with pytest.raises(ValueError):
        AirframeParams.from_mapping({**AIRFRAME, "azimuths_deg": [0, 120]})
    with pytest.raises(ValueError):
        dataclasses.replace(AF, throttle=dataclasses.replace(AF.throttle, flight_us=2100.0))


commands = st.lists(st.tuples(st.sampled_from(["arm", "start", "land", "abort", "disarm",
                                               "none", "none", "none"]),
                              st.lists(st.floats(-50, 50), min_size=13, max_size=13),
                              st.booleans()),
                    min_size=5, max_size=60)


@settings(max_examples=40, deadline=None)
@given(commands)
def test_guards_and_limits_under_random_inputs(seq):
    core = make_core()
    t = 0.0
    for cmd, v, valid in seq:
        if cmd == "start":
            core.start(t, [Waypoint(v[0], v[1], abs(v[2]) / 2 + 1, hold_s=1.0)])
        elif cmd != "none":
            getattr(core, cmd)(t)
        s = state(x=v[0], y=v[1], z=v[2] / 5, vx=v[3], vy=v[4], vz=v[5] / 5, heading=v[6],
                  roll=v[7] / 50, pitch=v[8] / 50, ax=v[9], ay=v[10], az=v[11], valid=valid)
        out = core.step(t, s)
        for ch, pw in out.pulses.items():
            assert LIMITS[ch].min <= pw <= LIMITS[ch].max
        assert all(abs(a) <= 1.0 + 1e-12 for a in out.servos)
        if out.phase in (P.DISARMED, P.ARMED):
            assert out.pulses[8] == 1000
        if out.phase in GROUND_PHASES:
            r, p, c = swash_command(out.pulses)
            assert c == pytest.approx(-1.0)
            assert out.command.roll == out.command.pitch == out.command.yaw == 0.0
        t += 0.5 + abs(v[12]) / 10
