"""The carrot's speed profile along a leg (companion.uav.carrot) and the flight plan flying it
(companion.uav.flight, ``cruise_accel_mps2``): no acceleration above the limit, a stop at the
last waypoint, the corner speed carried into the next leg."""

from __future__ import annotations

import math

import numpy as np
import pytest
from uav_helpers import state

from companion.uav.carrot import SpeedProfile, corner_speed
from companion.uav.flight import FlightParams, FlightPhase, FlightStateMachine, Waypoint
from companion.uav.throttle import ThrottleRamp

RAMP = ThrottleRamp(idle_us=1000.0, flight_us=1750.0, spool_up_s=10.0, spool_down_s=5.0)


def sampled(profile: SpeedProfile, n: int = 4001) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(t, distance, speed)`` over the leg and 1 s past its end."""
    t = np.linspace(0.0, profile.duration + 1.0, n)
    s, v = np.array([profile.at(x) for x in t]).T
    return t, s, v


@pytest.mark.parametrize(
    ("length", "v_start", "v_end"),
    [(30.0, 0.0, 0.0), (30.0, 1.5, 0.0), (30.0, 0.0, 1.2), (30.0, 1.0, 1.2), (2.0, 0.0, 0.0),
     (3.0, 1.5, 0.7)],
)
def test_the_trapezoid_keeps_the_acceleration_and_ends_at_the_waypoint(length, v_start, v_end):
    profile = SpeedProfile(length, cruise=1.5, accel=0.3, v_start=v_start, v_end=v_end)
    t, s, v = sampled(profile)
    during = t < profile.duration
    dt = np.diff(t)
    assert np.all(np.abs(np.diff(v[during])) <= 0.3 * dt[during[1:]][: during.sum() - 1] + 1e-9)
    assert np.all(np.diff(s) >= -1e-12) and s[-1] == length
    assert v[0] == pytest.approx(v_start) and v.max() <= 1.5 + 1e-12
    # the distance is the integral of the speed
    assert np.allclose(np.cumsum(0.5 * (v[1:] + v[:-1]) * dt)[during[1:]], s[1:][during[1:]],
                       atol=1e-3)
    assert profile.at(profile.duration - 1e-9)[1] == pytest.approx(v_end, abs=1e-6)


def test_a_long_leg_cruises_and_a_short_one_peaks_lower():
    long_leg = SpeedProfile(30.0, cruise=1.5, accel=0.3)
    assert long_leg.at(long_leg.duration / 2) == pytest.approx((15.0, 1.5))
    # 5 s up and 5 s down (3.75 m each), 22.5 m at 1.5 m/s between
    assert long_leg.duration == pytest.approx(25.0)
    short = SpeedProfile(2.0, cruise=1.5, accel=0.3)
    assert max(short.at(t)[1] for t in np.linspace(0, short.duration, 101)) == pytest.approx(
        math.sqrt(0.3 * 2.0), rel=1e-3)


def test_a_leg_too_short_for_the_change_ramps_over_its_length():
    profile = SpeedProfile(1.0, cruise=1.5, accel=0.3, v_start=1.5, v_end=0.0)
    assert profile.duration == pytest.approx(2.0 * 1.0 / 1.5)  # a constant 1.125 m/s^2
    assert profile.at(profile.duration)[0] == 1.0


def test_without_an_acceleration_the_carrot_moves_at_cruise_speed_throughout():
    profile = SpeedProfile(20.0, cruise=2.0, v_start=0.0, v_end=0.0)
    assert profile.duration == 10.0
    assert profile.at(0.001)[1] == 2.0 and profile.at(9.999)[1] == 2.0


def test_bad_profiles_are_refused():
    with pytest.raises(ValueError, match="accel"):
        SpeedProfile(10.0, 1.5, accel=0.0)
    with pytest.raises(ValueError, match="v_end"):
        SpeedProfile(10.0, 1.5, accel=0.3, v_end=2.0)
    with pytest.raises(ValueError, match="cruise_accel_mps2"):
        FlightParams(cruise_accel_mps2=-1.0)


def test_corner_speed_slows_for_the_turn_and_for_a_short_next_leg():
    assert corner_speed(1.5, 0.3, (10, 0, 0), (10, 0, 0)) == 1.5
    assert corner_speed(1.5, 0.3, (10, 0, 0), (10, 10, 0)) == pytest.approx(1.5 / math.sqrt(2))
    assert corner_speed(1.5, 0.3, (10, 0, 0), (0, 10, 0)) == pytest.approx(0.0, abs=1e-12)
    assert corner_speed(1.5, 0.3, (10, 0, 0), (-10, 1, 0)) == 0.0
    assert corner_speed(1.5, 0.3, (10, 0, 0), (1.0, 0, 0)) == pytest.approx(math.sqrt(0.6))


def fly_plan(waypoints: list[Waypoint], accel: float | None, until: float = 200.0,
             dt: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Fly ``waypoints`` at 1.5 m/s with a heli that is always at its target; returns the
    times and the target velocities (T, 3) from the start of the mission."""
    f = FlightStateMachine(
        FlightParams(hold_s=0.0, cruise_speed_mps=1.5, cruise_accel_mps2=accel,
                     land_after_mission=False), RAMP)
    f.step(0.0, state())
    f.arm(0.0)
    f.start(0.0, waypoints)
    f.step(10.0, state())
    x, y, z = 0.0, 0.0, 10.0
    times, vel = [], []
    t = 20.0
    while t < until:
        c = f.step(t, state(x=x, y=y, z=z))
        if c.phase is FlightPhase.MISSION and c.target is not None:
            times.append(t)
            vel.append((c.target.vx, c.target.vy, c.target.vz))
            x, y, z = c.target.x, c.target.y, c.target.z
        t += dt
    return np.array(times), np.array(vel)


def test_the_plan_starts_slows_through_corners_and_stops_gently():
    """A route with two 45-degree corners, a 90-degree one and a stop at the end: with
    0.3 m/s^2 the target's speed never changes faster than that, it stops at the 90-degree
    corner and at the end, and the only jumps left are the 45-degree corners' turns of the
    velocity at 1.06 m/s; at constant speed it jumps by 1.5 m/s at the start and the end."""
    wps = [Waypoint(30.0, 0.0, 10.0), Waypoint(50.0, 20.0, 10.0), Waypoint(50.0, 50.0, 10.0),
           Waypoint(20.0, 50.0, 10.0)]
    t, v = fly_plan(wps, accel=0.3)
    dv = np.linalg.norm(np.diff(v, axis=0), axis=1) / np.diff(t)
    speed = np.linalg.norm(v, axis=1)
    assert speed.max() == pytest.approx(1.5)
    assert np.all(np.abs(np.diff(speed)) / np.diff(t) <= 0.3 + 1e-6)
    assert speed[-1] == 0.0
    # the 90-degree corner (50, 50): the target passes it at rest
    at_corner = np.flatnonzero(np.abs(v[:, 0]) + np.abs(v[:, 1]) < 1e-9)
    assert at_corner.size and at_corner[0] < len(t) - 1
    turn = 2 * 1.5 / math.sqrt(2) * math.sin(math.pi / 8)
    jumps = np.flatnonzero(dv > 0.3 + 1e-6)
    assert len(jumps) == 2
    for j in jumps:
        assert np.linalg.norm(v[j + 1] - v[j]) == pytest.approx(turn, rel=0.02)
    t0, v0 = fly_plan(wps, accel=None)
    dv0 = np.linalg.norm(np.diff(v0, axis=0), axis=1)
    assert dv0.max() >= 1.5 - 1e-9
