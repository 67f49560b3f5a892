"""The alpha waits for its formation (companion.uav.assembly): the departure gate and the
flight plan holding its first leg (companion.uav.flight, ``hold_departure``), the formation
pace and the flight plan's legs flown at it (``set_pace``)."""

from __future__ import annotations

import pytest
from uav_helpers import state

from companion.uav.assembly import AssemblyGate, FormationPace
from companion.uav.flight import FlightParams, FlightPhase, FlightStateMachine, Waypoint
from companion.uav.throttle import ThrottleRamp

RAMP = ThrottleRamp(idle_us=1000.0, flight_us=1750.0, spool_up_s=10.0, spool_down_s=5.0)


def test_the_gate_waits_for_every_follower_to_settle_in_the_band():
    gate = AssemblyGate(timeout_s=60.0, settle_s=2.0)
    assert gate.hold(0.0, [True, False])
    assert gate.hold(1.0, [True, True])       # together since 1.0
    assert gate.hold(2.5, [True, True])
    assert gate.hold(2.9, [False, True])      # one left again: the settling restarts
    assert gate.hold(3.0, [True, True])
    assert not gate.hold(5.0, [True, True])


def test_the_gate_gives_up_at_its_timeout_and_waits_for_no_one_unheard():
    gate = AssemblyGate(timeout_s=10.0)
    assert gate.hold(100.0, [False])
    assert gate.hold(109.9, [False])
    assert not gate.hold(110.0, [False])
    assert not AssemblyGate(10.0).hold(0.0, [])


def test_bad_gates_are_refused():
    with pytest.raises(ValueError, match="timeout_s"):
        AssemblyGate(0.0)
    with pytest.raises(ValueError, match="settle_s"):
        AssemblyGate(10.0, settle_s=-1.0)


def test_a_held_departure_keeps_the_carrot_at_the_start_then_flies_the_leg():
    f = FlightStateMachine(FlightParams(hold_s=0.0, cruise_speed_mps=1.5, cruise_accel_mps2=0.3),
                           RAMP)
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0, [Waypoint(30.0, 0.0, 10.0)])
    f.step(10.0, state())
    assert f.step(20.0, state(z=10.0)).phase is FlightPhase.MISSION
    for t in (20.0, 30.0, 40.0):
        f.hold_departure(t, True)
        c = f.step(t, state(z=10.0))
        assert (c.target.x, c.target.vx) == (0.0, 0.0) and not f.departed
    f.hold_departure(41.0, False)
    assert f.departed
    c = f.step(46.0, state(z=10.0))
    # the leg runs from the last held instant (40 s): 5 s up to 1.5 m/s (3.75 m), then 1 s
    assert c.target.x == pytest.approx(3.75 + 1.5)
    f.hold_departure(47.0, True)                             # once left, never held again
    assert f.step(48.0, state(x=5.0, z=10.0)).target.x > c.target.x


def test_the_pace_follows_the_shallowest_follower_at_a_limited_rate():
    pace = FormationPace(full_depth=1.0, rate=0.2, patience_s=20.0)
    out = False  # the outer edge is each one's
    assert pace.update(0.0, {2: (out, 3.0), 3: (out, 2.0)}) == 1.0   # every one deep
    assert pace.update(1.0, {2: (out, 3.0), 3: (out, 0.5)}) == pytest.approx(0.8)
    assert pace.update(2.0, {2: (out, 3.0), 3: (out, 0.5)}) == pytest.approx(0.6)
    assert pace.update(3.0, {2: (out, 3.0), 3: (out, 0.5)}) == pytest.approx(0.5)
    assert pace.update(10.0, {2: (out, 3.0), 3: (out, -1.0)}) == 0.0   # one outside: wait
    assert pace.update(11.0, {2: (out, 3.0), 3: (out, 2.0)}) == pytest.approx(0.2)
    assert pace.update(20.0, {}) == 1.0                                  # no one heard


def test_a_follower_nearing_its_edge_slows_the_route_a_second_ahead():
    """Depth falling from 2.0 at 1 per second: at 1.5 it is predicted at 0.5 (half pace with
    full_depth 1), at 1.0 at 0; a follower standing at 0.8 costs 0.8; moving away from its
    edge it is not predicted deeper than it is; a new edge restarts the history."""
    pace = FormationPace(full_depth=1.0, rate=100.0, patience_s=20.0, lookahead_s=1.0)
    for k in range(11):
        t = 0.05 * k
        got = pace.update(t, {2: (False, 2.0 - t)})
    assert got == pytest.approx(0.5)                       # at 1.5, 0.5 a second ahead
    for k in range(11, 21):
        t = 0.05 * k
        got = pace.update(t, {2: (False, 2.0 - t)})
    assert got == pytest.approx(0.0, abs=1e-9)             # at 1.0 closing at 1/s: 0.0
    steady = FormationPace(full_depth=1.0, rate=100.0, patience_s=20.0)
    for k in range(40):
        got = steady.update(0.05 * k, {2: (False, 0.8)})
    assert got == pytest.approx(0.8)
    for k in range(40, 60):                                # moving away from the edge
        got = steady.update(0.05 * k, {2: (False, 0.8 + 0.05 * (k - 40))})
    assert got == pytest.approx(1.0)
    steady.update(3.0, {2: (True, 0.9)})                   # the other edge: no history
    assert steady.update(3.05, {2: (True, 0.9)}) == pytest.approx(0.9)


def test_a_follower_out_longer_than_the_patience_is_left_behind_until_it_returns():
    pace = FormationPace(full_depth=1.0, rate=1.0, patience_s=20.0)
    out = False
    assert pace.update(0.0, {2: (out, 2.0), 3: (out, -5.0)}) == 0.0
    assert pace.update(20.0, {2: (out, 2.0), 3: (out, -5.0)}) == 0.0
    assert pace.update(21.0, {2: (out, 2.0), 3: (out, -5.0)}) == 1.0    # 3 is left behind
    assert pace.update(22.0, {2: (out, 2.0), 3: (out, 0.3)}) == pytest.approx(0.3)
    assert pace.update(23.0, {2: (out, 2.0), 3: (out, -0.1)}) == 0.0    # a new excursion
    with pytest.raises(ValueError, match="full_depth"):
        FormationPace(0.0, 1.0, 20.0)


def test_the_leg_is_flown_at_the_pace():
    """At pace 0.5 from 20 s the carrot moves, and is fed forward, at half its profile."""
    def plan():
        f = FlightStateMachine(FlightParams(hold_s=0.0, cruise_speed_mps=2.0,
                                            cruise_accel_mps2=None), RAMP)
        f.step(0.0, state())
        f.arm(0.0)
        f.start(0.0, [Waypoint(100.0, 0.0, 10.0)])
        f.step(10.0, state())
        assert f.step(20.0, state(z=10.0)).phase is FlightPhase.MISSION
        f.hold_departure(20.0, False)
        return f
    full, half = plan(), plan()
    half.set_pace(20.0, 0.5)
    a, b = full.step(30.0, state(z=10.0)).target, half.step(30.0, state(z=10.0)).target
    assert (a.x, a.vx) == pytest.approx((20.0, 2.0))
    assert (b.x, b.vx) == pytest.approx((10.0, 1.0))
    half.set_pace(30.0, 1.0)
    assert half.step(35.0, state(z=10.0)).target.x == pytest.approx(20.0)
    with pytest.raises(ValueError, match="pace"):
        half.set_pace(36.0, 1.5)
