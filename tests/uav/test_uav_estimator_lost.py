"""Estimator invalid in the air -> blind landing (docs/failsafes.md, "UAV estimator invalid in
the air"): the state machine's paths and the core's blind outputs."""

from __future__ import annotations

import pytest
from uav_helpers import make_core, state

from companion.uav.flight import FlightParams, FlightPhase, FlightStateMachine
from companion.uav.throttle import ThrottleRamp

P = FlightPhase
RAMP = ThrottleRamp(idle_us=1000.0, flight_us=1750.0, spool_up_s=10.0, spool_down_s=5.0)


def fsm(**kw) -> FlightStateMachine:
    return FlightStateMachine(FlightParams(**kw), RAMP)


def to_mission(f, t: float = 0.0):
    f.step(t, state())
    f.arm(t)
    f.start(t)
    f.step(t + 10.0, state())
    f.step(t + 20.0, state(z=10.0))
    assert f.phase is P.MISSION
    return f


def test_invalid_in_mission_blind_land_then_spool_down():
    f = to_mission(fsm())
    f.step(30.0, state(x=3.0, y=4.0, z=10.0))
    assert f.step(30.1, state(x=50.0, z=20.0, valid=False)).phase is P.MISSION
    assert f.step(30.6, state(x=50.0, z=20.0, valid=False)).phase is P.MISSION   # 0.5 s: not yet
    c = f.step(30.7, state(x=50.0, z=20.0, valid=False))
    assert c.phase is P.BLIND_LAND and c.blind_collective == pytest.approx(-0.04)
    assert (c.target.x, c.target.y, c.target.z) == (3.0, 4.0, 10.0)      # last valid, not 50 m
    assert f.airborne()
    # timed for the last valid height: 10 m / 0.4 m/s + 5 s = 30 s
    c = f.step(50.7, state(valid=False))
    assert c.phase is P.BLIND_LAND and c.target.z == pytest.approx(2.0)
    assert f.step(60.69, state(valid=False)).phase is P.BLIND_LAND
    c = f.step(60.71, state(valid=False))
    assert c.phase is P.SPOOL_DOWN and c.target is None and c.collective_cap == -1.0
    assert not f.airborne()
    assert f.step(66.0, state(valid=False)).phase is P.DISARMED


def test_invalid_in_takeoff_airborne_blind_lands_on_ground_spools_down():
    f = fsm()
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0)
    f.step(10.0, state())
    f.step(14.0, state(z=4.0))
    assert f.phase is P.TAKEOFF
    f.step(14.2, state(valid=False))
    assert f.step(14.8, state(valid=False)).phase is P.BLIND_LAND
    g = fsm()
    g.step(0.0, state())
    g.arm(0.0)
    g.start(0.0)
    g.step(10.0, state(z=0.1))
    g.step(10.5, state(valid=False))
    assert g.step(11.1, state(valid=False)).phase is P.SPOOL_DOWN    # never left the pad


def test_invalid_in_land_goes_blind():
    f = to_mission(fsm())
    assert f.land(21.0) and f.phase is P.LAND
    f.step(22.0, state(z=9.5))
    f.step(22.1, state(valid=False))
    c = f.step(22.7, state(valid=False))
    assert c.phase is P.BLIND_LAND and c.target.z == pytest.approx(9.5)


def test_valid_again_mid_descent_resumes_land_from_where_it_is():
    f = to_mission(fsm())
    f.step(30.0, state(z=10.0))
    f.step(30.1, state(valid=False))
    assert f.step(30.7, state(valid=False)).phase is P.BLIND_LAND
    f.step(36.0, state(x=2.0, y=-1.0, z=6.0))                        # valid again ...
    assert f.step(36.4, state(x=2.0, y=-1.0, z=6.0)).phase is P.BLIND_LAND   # ... not for 0.5 s
    c = f.step(36.6, state(x=2.0, y=-1.0, z=5.9))
    assert c.phase is P.LAND
    assert (c.target.x, c.target.y) == (2.0, -1.0) and c.target.z <= 5.9    # no climb back
    assert c.blind_collective is None
    f.step(48.0, state(x=2.0, y=-1.0, z=0.1))
    assert f.step(49.1, state(x=2.0, y=-1.0, z=0.1)).phase is P.SPOOL_DOWN


def test_valid_on_ground_during_blind_descent_lands():
    f = to_mission(fsm())
    f.step(30.0, state(z=10.0))
    f.step(30.1, state(valid=False))
    f.step(30.7, state(valid=False))
    for t in (50.0, 50.6, 51.0, 51.7):
        f.step(t, state(z=0.05))
    assert f.phase is P.SPOOL_DOWN                                   # before the 30 s timer


def test_abort_and_land_while_invalid_in_the_air_do_not_spool_down():
    f = to_mission(fsm())
    f.step(30.0, state(z=10.0))
    f.step(30.1, state(z=0.0, valid=False))                         # a bogus height, not believed
    assert f.airborne()
    assert f.abort(30.2) and f.phase is P.LAND
    c = f.step(30.3, state(z=0.0, valid=False))
    assert c.phase is P.LAND and c.target.z == pytest.approx(10.0, abs=0.1)
    for t in (30.4, 31.0, 32.0):                                   # LAND needs a valid state
        c = f.step(t, state(z=0.0, valid=False))
    assert c.phase is P.BLIND_LAND
    assert f.abort(33.0) and f.land(33.0) and f.phase is P.BLIND_LAND


def test_brief_invalid_state_takes_no_transition():
    f = to_mission(fsm())
    assert f.land(21.0)
    f.step(22.0, state(z=0.1))
    f.step(22.2, state(z=0.1, valid=False))
    f.step(23.1, state(z=0.1))
    assert f.phase is P.LAND                                      # landed timer restarted
    f.step(24.2, state(z=0.1))
    assert f.phase is P.SPOOL_DOWN


@pytest.mark.parametrize("kw", [{"estimator_timeout_s": 0.0}, {"blind_descent_rate_mps": 0.0},
                                {"blind_collective": 0.1}, {"blind_collective": -1.0},
                                {"blind_hold_s": -1.0}])
def test_params_are_checked(kw):
    with pytest.raises(ValueError):
        FlightParams(**kw)


def _core_in_mission():
    core = make_core()
    core.step(0.0, state())
    core.arm(0.0)
    core.start(0.0)
    core.step(10.0, state())
    t = 10.0
    while core.phase is not P.MISSION:
        t += 0.02
        core.step(t, state(z=min(10.0, t - 10.0)))
    for _ in range(300):
        t += 0.02
        core.step(t, state(z=10.0, roll=0.02, pitch=-0.01))
    return core, t


def test_core_blind_outputs_hold_trim_tail_neutral_collective_below_trim():
    core, t = _core_in_mission()
    hover = core.step(t + 0.02, state(z=10.0, roll=0.02, pitch=-0.01))
    trim = core.controller.trim
    core.step(t + 0.1, state(valid=False))
    out = core.step(t + 0.7, state(x=40.0, vx=5.0, z=30.0, roll=0.02, pitch=-0.01, valid=False))
    assert out.phase is P.BLIND_LAND
    assert out.command.yaw == 0.0
    assert out.command.collective == pytest.approx(trim[2] - 0.04, abs=1e-6)
    assert out.command.roll == pytest.approx(hover.command.roll, abs=0.02)
    assert out.command.pitch == pytest.approx(hover.command.pitch, abs=0.02)
    # position and velocity do not matter, attitude does
    again = core.step(t + 0.8, state(x=-40.0, vy=-5.0, roll=0.02, pitch=-0.01, valid=False))
    assert again.command == out.command
    tilted = core.step(t + 0.9, state(roll=0.2, pitch=-0.01, valid=False))
    assert tilted.command.roll < out.command.roll                    # levels against the tilt
    assert core.controller.trim == trim                              # held, not advanced


def test_core_guards_hold_while_invalid():
    core = make_core()
    out = core.step(0.0, state(valid=False))
    assert out.throttle_us == 1000.0 and out.command.collective == -1.0
    core.arm(0.0)
    out = core.step(1.0, state(valid=False))
    assert out.phase is P.ARMED and out.throttle_us == 1000.0 and out.command.collective == -1.0
    core, t = _core_in_mission()
    core.step(t + 0.1, state(valid=False))
    core.step(t + 0.7, state(valid=False))
    t_end = t + 0.7 + 10.0 / 0.4 + 5.0 + 0.1
    out = core.step(t_end, state(valid=False))
    assert out.phase is P.SPOOL_DOWN and out.command.collective == -1.0
    assert out.command.roll == 0.0 and out.command.yaw == 0.0
    out = core.step(t_end + 6.0, state(valid=False))
    assert out.phase is P.DISARMED and out.throttle_us == 1000.0
