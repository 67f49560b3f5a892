"""The alpha's departure gate (companion.uav.assembly) and the flight plan holding its first leg
(companion.uav.flight, ``hold_departure``)."""

from __future__ import annotations

import pytest
from uav_helpers import state

from companion.uav.assembly import AssemblyGate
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
