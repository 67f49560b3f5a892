"""The off-nominal UAV's pure parts: the collective trim (companion.uav.trim: tracking gate,
anti-windup, limit, sink), the take-off timeout and the landing fallback of the flight state
machine (companion.uav.flight)."""

from __future__ import annotations

import pytest
from uav_helpers import make_core, state

from companion.uav.flight import FlightParams, FlightPhase, FlightStateMachine
from companion.uav.throttle import ThrottleRamp
from companion.uav.trim import CollectiveTrim, TrimGains

P = FlightPhase
RAMP = ThrottleRamp(idle_us=1000.0, flight_us=1750.0, spool_up_s=10.0, spool_down_s=5.0)
GAINS = TrimGains(rate_per_s=0.025, zone_m=1.0, limit=0.4, still_mps=0.2, sink_rate_per_s=0.05)


def test_trim_tracks_outside_the_zone_while_still_or_drifting_away_only():
    t = CollectiveTrim(GAINS)
    t.track(1.0, 0.9, 0.0, 0.0)                    # inside the zone: the integrator's work
    t.track(1.0, 3.0, 0.5, 0.0)                    # climbing toward a target above: a transit
    assert t.value == 0.0
    t.track(1.0, 3.0, 0.1, 0.0)                    # low and still
    assert t.value == pytest.approx(0.025)
    t.track(1.0, -3.0, 0.8, 0.0)                   # high and still climbing away
    assert t.value == pytest.approx(0.0)
    for _ in range(100):
        t.track(1.0, -3.0, 0.0, 0.0)
    assert t.value == pytest.approx(-0.4)          # the limit


def test_trim_anti_windup_at_the_cap_and_the_ends():
    t = CollectiveTrim(GAINS)
    t.track(1.0, 5.0, 0.0, command=0.3, ceiling=0.3)     # at the take-off cap: held
    t.track(1.0, 5.0, 0.0, command=1.0)                  # at full collective: held
    assert t.value == 0.0
    t.track(1.0, -5.0, 0.0, command=-1.0)                # at minimum: held
    assert t.value == 0.0
    t.track(1.0, -5.0, 0.0, command=0.3, ceiling=0.3)    # down is free at the cap
    assert t.value == pytest.approx(-0.025)


def test_trim_sink_drives_the_vertical_speed_to_the_sink_rate_without_the_limit():
    t = CollectiveTrim(GAINS)
    for _ in range(200):
        t.sink(0.5, 0.0, 0.3, command=0.0)         # floating: down at the full sink rate
    assert t.value == pytest.approx(-2.0)          # past the tracking limit
    t.reset()
    t.sink(1.0, -0.3, 0.3, command=0.0)            # sinking at the rate: held
    assert t.value == 0.0
    t.sink(1.0, -0.9, 0.3, command=0.0)            # sinking too fast: up
    assert t.value == pytest.approx(0.05)
    t.sink(1.0, 0.0, 0.3, command=-1.0)            # at minimum collective: held
    assert t.value == pytest.approx(0.05)
    with pytest.raises(ValueError, match="sink rate"):
        t.sink(1.0, 0.0, 0.0, 0.0)
    with pytest.raises(ValueError, match="limit"):
        TrimGains(limit=1.5)


def test_core_trims_on_the_pad_in_takeoff_until_the_heli_lifts():
    """A heli on its pad in TAKEOFF under a collective the table cannot raise (the target far
    above, the command below the cap): the trim raises the collective; the default (off)
    leaves it where the table puts it."""
    core = make_core(takeoff_collective_rate_per_s=1.0)
    core.controller.collective_trim = CollectiveTrim(GAINS)
    off = make_core(takeoff_collective_rate_per_s=1.0)
    for c in (core, off):
        c.step(0.0, state())
        c.arm(0.0)
        c.start(0.0)
        c.step(10.0, state())
    t = 10.0
    while t < 30.0:
        t += 0.02
        out, base = core.step(t, state()), off.step(t, state())
    assert core.phase is P.TAKEOFF
    assert core.controller.collective_trim.value == pytest.approx(0.4)
    assert out.command.collective > base.command.collective + 0.39


def _flying(**kw) -> FlightStateMachine:
    f = FlightStateMachine(FlightParams(**kw), RAMP)
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0)
    f.step(10.0, state())
    assert f.phase is P.TAKEOFF
    return f


def test_takeoff_timeout_on_the_pad_lands_then_spools_down():
    """On the pad (or floating below landed_height_m in ground effect) the timeout lands, and
    LAND's touchdown rule spools down after its hold: no drop at minimum collective."""
    f = _flying(takeoff_timeout_s=20.0)                # climb 10 s + 20 s
    assert f.step(39.9, state(z=0.2)).phase is P.TAKEOFF
    c = f.step(40.1, state(z=0.2))
    assert c.phase is P.LAND and c.target.z == pytest.approx(0.2) and c.collective_cap == 1.0
    assert f.step(41.0, state(z=0.05)).phase is P.LAND      # low and still since 40.1
    assert f.step(41.2, state(z=0.05)).phase is P.SPOOL_DOWN


def test_takeoff_timeout_in_the_air_lands_and_none_waits_for_ever():
    f = _flying(takeoff_timeout_s=20.0)
    f.step(30.0, state(z=7.0))
    c = f.step(40.1, state(z=7.5))                     # 2.5 m short of 10 m
    assert c.phase is P.LAND and c.target.z == pytest.approx(7.5)
    g = _flying(takeoff_timeout_s=None)
    assert g.step(1000.0, state(z=7.5)).phase is P.TAKEOFF


def test_landing_fallback_sinks_until_down_then_spools_down():
    f = _flying(land_timeout_s=10.0, land_fallback_sink_mps=0.3)
    f.step(20.0, state(z=10.0))
    assert f.phase is P.MISSION and f.land(20.0)
    # The target reaches its bottom (1 m below home) after 11 / 0.5 = 22 s: at t = 42.
    c = f.step(52.0, state(z=0.8))                     # floating 0.8 m up, 10 s later
    assert c.phase is P.LAND and c.sink_mps is None
    c = f.step(52.1, state(z=0.8))
    assert c.sink_mps == 0.3 and c.target.z == pytest.approx(0.8) and c.target.vz == -0.3
    f.step(55.0, state(z=0.6))                         # down on a pad 0.6 m high by the estimate
    assert f.step(55.9, state(z=0.6)).phase is P.LAND
    assert f.step(56.1, state(z=0.6)).phase is P.SPOOL_DOWN
