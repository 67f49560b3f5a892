"""Flight state machine (companion.uav.flight): every transition, the abort paths and the guards."""

from __future__ import annotations

import dataclasses

import pytest
from uav_helpers import state

from companion.uav.flight import FlightParams, FlightPhase, FlightStateMachine, Waypoint
from companion.uav.throttle import ThrottleRamp

P = FlightPhase
RAMP = ThrottleRamp(idle_us=1000.0, flight_us=1750.0, spool_up_s=10.0, spool_down_s=5.0)


def fsm(**kw) -> FlightStateMachine:
    return FlightStateMachine(FlightParams(**kw), RAMP)


def airborne(f: FlightStateMachine, t: float = 0.0) -> FlightStateMachine:
    """Take ``f`` through spool-up and take-off into MISSION (hovering over home at 10 m)."""
    f.step(t, state())
    f.arm(t)
    f.start(t)
    f.step(t + 10.0, state())
    assert f.phase is P.TAKEOFF
    f.step(t + 20.0, state(z=10.0))
    assert f.phase is P.MISSION
    return f


def test_nominal_flight_through_every_phase():
    f = fsm(hold_s=2.0)
    c = f.step(0.0, state())
    assert (c.phase, c.throttle_us, c.target, c.collective_cap) == (P.DISARMED, 1000.0, None, -1)
    assert not f.start(0.5)
    assert f.arm(1.0) and f.phase is P.ARMED and not f.arm(1.0)
    assert f.step(1.5, state()).throttle_us == 1000.0
    wps = [Waypoint(10.0, 0.0, 10.0), Waypoint(10.0, 10.0, 8.0, hold_s=1.0, heading=1.0)]
    assert f.start(2.0, wps) and f.phase is P.SPOOL_UP
    assert f.home == (0.0, 0.0, 0.0, 0.0)
    c = f.step(7.0, state())
    assert (c.phase, c.throttle_us, c.target, c.collective_cap) == (P.SPOOL_UP, 1375.0, None, -1)
    assert f.step(11.99, state()).phase is P.SPOOL_UP
    c = f.step(12.0, state())
    assert c.phase is P.TAKEOFF and c.throttle_us == 1750.0 and c.collective_cap == -1.0
    assert (c.target.x, c.target.y, c.target.z) == (0.0, 0.0, 0.0)
    c = f.step(14.0, state(z=1.0))
    assert c.target.z == pytest.approx(2.0) and c.collective_cap == pytest.approx(0.0)
    assert f.step(21.0, state(z=10.0)).phase is P.TAKEOFF          # target still rising
    assert f.step(22.0, state(z=8.0)).phase is P.TAKEOFF           # not at altitude
    c = f.step(22.5, state(z=9.6))
    assert c.phase is P.MISSION and c.waypoint_index == 0
    assert (c.target.x, c.target.y, c.target.z) == (10.0, 0.0, 10.0)
    assert f.step(23.0, state(x=5.0, z=10.0)).waypoint_index == 0  # outside acceptance radius
    f.step(24.0, state(x=8.5, z=10.0))                              # reached (2 m radius)
    assert f.step(25.9, state(x=9.0, z=10.0)).waypoint_index == 0
    c = f.step(26.0, state(x=9.0, z=10.0))
    assert c.waypoint_index == 1 and (c.target.y, c.target.z, c.target.heading) == (10.0, 8.0, 1.0)
    f.step(27.0, state(x=10.0, y=10.0, z=8.2))
    c = f.step(28.0, state(x=10.0, y=10.0, z=8.2))
    assert c.phase is P.LAND and c.target.z == pytest.approx(8.2) and c.target.heading == 1.0
    c = f.step(30.0, state(x=10.0, y=10.0, z=7.0, vz=-0.5))
    assert c.target.z == pytest.approx(7.2) and c.collective_cap == 1.0
    assert f.step(60.0, state(x=10, y=10, z=0.5)).target.z == pytest.approx(-1.0)  # touchdown
    f.step(61.0, state(x=10.0, y=10.0, z=0.1))
    assert f.step(61.9, state(x=10.0, y=10.0, z=0.1)).phase is P.LAND
    c = f.step(62.0, state(x=10.0, y=10.0, z=0.1))
    assert c.phase is P.SPOOL_DOWN and c.throttle_us == 1750.0 and c.target is None
    assert f.step(64.5, state(z=0.1)).throttle_us == pytest.approx(1375.0)
    c = f.step(67.0, state(z=0.1))
    assert c.phase is P.DISARMED and c.throttle_us == 1000.0


def test_landed_detection_needs_a_still_hold():
    f = airborne(fsm(landed_hold_s=1.0))
    f.step(21.0, state(z=10.0))
    assert f.land(21.0) and f.phase is P.LAND
    f.step(30.0, state(z=0.1))
    f.step(30.5, state(z=0.1, vz=-0.5))                          # still moving: reset
    assert f.step(31.2, state(z=0.1)).phase is P.LAND
    assert f.step(32.2, state(z=0.1)).phase is P.SPOOL_DOWN


def test_mission_without_waypoints_hovers_over_home_until_land():
    f = airborne(fsm())
    c = f.step(100.0, state(x=1.0, z=10.0))
    assert c.phase is P.MISSION and (c.target.x, c.target.z) == (0.0, 10.0)
    assert f.land(100.0) and f.phase is P.LAND
    assert f.land(101.0)                                          # already landing


def test_abort_disarmed_and_armed():
    f = fsm()
    assert f.abort(0.0) and f.phase is P.DISARMED
    f.arm(1.0)
    assert f.abort(2.0) and f.phase is P.DISARMED
    f.arm(3.0)
    assert f.disarm(4.0) and f.phase is P.DISARMED


def test_abort_during_spool_up_ramps_down_from_the_throttle_reached():
    f = fsm()
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0)
    assert f.step(4.0, state()).throttle_us == pytest.approx(1300.0)
    assert not f.disarm(4.0)
    f.abort(4.0)
    c = f.step(4.0, state())
    assert c.phase is P.SPOOL_DOWN and c.throttle_us == pytest.approx(1300.0)
    assert f.step(5.0, state()).throttle_us == pytest.approx(1150.0)
    assert f.step(6.0, state()).phase is P.DISARMED                # 300 us at 150 us/s


def test_abort_in_takeoff_on_the_ground_spools_down():
    f = fsm()
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0)
    f.step(10.0, state())
    f.step(10.5, state(z=0.05))
    assert f.phase is P.TAKEOFF
    f.abort(10.5)
    assert f.phase is P.SPOOL_DOWN


def test_abort_airborne_lands_where_it_was_going():
    f = airborne(fsm())
    f.start(20.0, [Waypoint(30.0, 0.0, 10.0)])                    # refused: not ARMED
    f.step(21.0, state(x=3.0, z=12.0))
    f.abort(21.0)
    assert f.phase is P.LAND
    c = f.step(21.0, state(x=3.0, z=12.0))
    assert (c.target.x, c.target.y, c.target.z) == (0.0, 0.0, 12.0)
    assert f.abort(22.0) and f.phase is P.LAND
    f.step(40.0, state(z=0.0))
    f.step(41.0, state(z=0.0))
    assert f.phase is P.SPOOL_DOWN
    f.abort(41.0)
    assert f.phase is P.SPOOL_DOWN


def test_abort_in_mission_mid_waypoints():
    f = fsm()
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0, [Waypoint(30.0, 0.0, 10.0), Waypoint(30.0, 30.0, 10.0)])
    f.step(10.0, state())
    f.step(20.0, state(z=10.0))
    c = f.step(25.0, state(x=12.0, z=10.0))
    assert c.phase is P.MISSION and c.target.x == 30.0
    f.abort(25.0)
    c = f.step(25.0, state(x=12.0, z=10.0))
    assert c.phase is P.LAND and (c.target.x, c.target.y) == (30.0, 0.0)


def test_no_take_off_without_a_valid_state():
    f = fsm()
    f.arm(0.0)
    f.start(0.0)
    assert f.step(15.0, state(valid=False)).phase is P.SPOOL_UP
    assert f.home is None
    assert f.step(16.0, state(x=2.0)).phase is P.TAKEOFF
    assert f.home[0] == 2.0


def test_params_validation():
    with pytest.raises(ValueError):
        FlightParams(climb_rate_mps=0.0)
    with pytest.raises(ValueError):
        FlightParams(hold_s=-1.0)


def test_cruise_speed_moves_the_target_along_the_leg():
    f = fsm(hold_s=0.0, cruise_speed_mps=2.0)
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0, [Waypoint(20.0, 0.0, 10.0), Waypoint(20.0, 10.0, 10.0)])
    f.step(10.0, state())
    c = f.step(20.0, state(z=10.0))
    assert c.phase is P.MISSION
    assert (c.target.x, c.target.y) == pytest.approx((0.0, 0.0))
    c = f.step(25.0, state(x=9.0, z=10.0))
    assert (c.target.x, c.target.y, c.target.z) == pytest.approx((10.0, 0.0, 10.0))
    c = f.step(29.0, state(x=17.0, z=10.0))
    assert (c.target.x, c.target.y) == pytest.approx((18.0, 0.0)) and c.waypoint_index == 0
    c = f.step(40.0, state(x=19.5, z=10.0))
    assert c.waypoint_index == 1 and (c.target.x, c.target.y) == pytest.approx((20.0, 0.0))
    c = f.step(40.5, state(x=19.8, z=10.0))
    assert (c.target.x, c.target.y) == pytest.approx((20.0, 1.0))


def test_cruise_speed_must_be_positive():
    with pytest.raises(ValueError, match="cruise_speed_mps"):
        FlightParams(cruise_speed_mps=0.0)


def test_take_over_in_the_air_lands_where_it_is_and_never_on_the_pad():
    f = fsm()
    # Resting armed, the autopilot a few decimetres off about its home: not flying.
    assert not f.take_over(1.0, state(x=3.0, y=4.0, z=0.45), 0.45)
    assert f.phase is P.DISARMED
    assert not f.take_over(1.0, dataclasses.replace(state(z=10.0), valid=False), 10.0)
    assert f.take_over(2.0, state(x=3.0, y=4.0, z=10.5), 10.0)
    assert f.phase is P.LAND and f.home[2] == pytest.approx(0.5) and f.airborne()
    c = f.step(2.0, state(x=3.0, y=4.0, z=10.5))
    assert c.phase is P.LAND and c.throttle_us == 1750.0  # flight throttle at once, no spool-up
    assert (c.target.x, c.target.y, c.target.z) == pytest.approx((3.0, 4.0, 10.5))
    assert not f.take_over(3.0, state(z=10.0), 10.0)  # once
    # The home height from the autopilot was 0.4 m low: still lands once down and still.
    f.step(30.0, state(x=3.0, y=4.0, z=0.9))
    assert f.step(31.5, state(x=3.0, y=4.0, z=0.9)).phase is P.SPOOL_DOWN


def test_take_over_only_before_a_flight_started():
    f = airborne(fsm())
    assert not f.take_over(30.0, state(z=10.0), 10.0)
