"""Ackermann mapping of companion.ugv.drive: geometry, limits, dead band, outputs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.angles import wrap_pi
from companion.ugv.drive import (
    DriveCommand,
    DriveParams,
    drive_command,
    drive_one,
    pulse_width,
    steering_pulse,
    to_rc_pulses,
    to_velocity_target,
    travel_limit,
    turning_radius,
)

P = DriveParams()


def unit(angle: float, mag: float = 1.0) -> np.ndarray:
    return mag * np.array([math.cos(angle), math.sin(angle)])


def bicycle_step(x, y, th, cmd: DriveCommand, dt: float, wheelbase: float):
    """Kinematic bicycle (rear-axle reference): +steering turns clockwise."""
    x += cmd.speed_mps * math.cos(th) * dt
    y += cmd.speed_mps * math.sin(th) * dt
    th -= cmd.speed_mps * math.tan(cmd.steering_rad) / wheelbase * dt
    return x, y, th


def test_turning_radius_is_wheelbase_over_tan_delta():
    assert turning_radius(0.3, 0.335) == pytest.approx(0.335 / math.tan(0.3))
    assert turning_radius(-0.3, 0.335) == pytest.approx(0.335 / math.tan(0.3))
    assert turning_radius(0.0, 0.335) == math.inf
    assert P.min_turning_radius_m == pytest.approx(P.wheelbase_m / math.tan(P.max_steer_rad))


def test_full_lock_circle_on_bicycle_has_min_turning_radius():
    """Driving the commanded full-lock turn traces a circle of radius L / tan(max steer)."""
    cmd = drive_command(unit(2.0), 0.0, P)  # target behind on the left: full lock left
    assert cmd.steering_rad == pytest.approx(-P.max_steer_rad)
    x, y, th = 0.0, 0.0, 0.0
    fixed = DriveCommand(cmd.steering_rad, 1.0)
    pts = []
    for _ in range(4000):
        x, y, th = bicycle_step(x, y, th, fixed, 0.001, P.wheelbase_m)
        pts.append((x, y))
    pts = np.array(pts)
    # Turning left (CCW): the centre is at (0, R) on the left of the start.
    r = np.hypot(pts[:, 0], pts[:, 1] - P.min_turning_radius_m)
    assert np.allclose(r, P.min_turning_radius_m, rtol=2e-3)


def test_steering_sign_right_is_positive():
    right = drive_command(unit(-0.3), 0.0, P)
    left = drive_command(unit(0.3), 0.0, P)
    assert right.steering_rad > 0 > left.steering_rad
    assert right.steering_rad == pytest.approx(-left.steering_rad)


def test_straight_ahead_speed_scales_with_magnitude_and_saturates():
    a = drive_command(unit(0.0, 0.5), 0.0, P)
    assert a.steering_rad == pytest.approx(0.0)
    assert a.speed_mps == pytest.approx(0.5 * P.speed_gain)
    big = drive_command(unit(0.0, 50.0), 0.0, P)
    assert big.speed_mps == pytest.approx(P.max_speed_mps)


def test_pure_pursuit_geometry_for_small_errors():
    err = 0.1
    cmd = drive_command(unit(err), 0.0, P)
    expected = math.atan(P.wheelbase_m * 2 * math.sin(err) / P.lookahead_m)
    assert cmd.steering_rad == pytest.approx(-expected)


@settings(max_examples=200, deadline=None)
@given(
    st.floats(-math.pi, math.pi),
    st.floats(0.0, 20.0),
    st.floats(-math.pi, math.pi),
)
def test_limits_hold_everywhere(angle, mag, heading):
    cmd = drive_command(unit(angle, mag), heading, P)
    assert abs(cmd.steering_rad) <= P.max_steer_rad + 1e-12
    assert 0.0 <= cmd.speed_mps <= P.max_speed_mps + 1e-12


def test_slower_in_sharp_turns_with_floor():
    speeds = [drive_command(unit(e, 1.0), 0.0, P).speed_mps for e in (0.0, 0.4, 0.8, 1.2, 1.5)]
    assert all(a > b for a, b in zip(speeds, speeds[1:], strict=False))
    assert speeds[1] == pytest.approx(P.speed_gain * math.cos(0.4))
    assert speeds[-1] == pytest.approx(P.speed_gain * P.turn_speed_floor)


def test_target_behind_turns_full_lock_slowly_toward_its_side():
    left_behind = drive_command(unit(math.pi - 0.2, 2.0), 0.0, P)
    right_behind = drive_command(unit(-math.pi + 0.2, 2.0), 0.0, P)
    assert left_behind.steering_rad == pytest.approx(-P.max_steer_rad)
    assert right_behind.steering_rad == pytest.approx(P.max_steer_rad)
    for cmd in (left_behind, right_behind):
        assert cmd.speed_mps == pytest.approx(P.behind_speed_mps)


def test_target_behind_bicycle_comes_around_and_heads_to_it():
    x, y, th = 0.0, 0.0, 0.0
    target = np.array([-20.0, 1.0])
    settled = False
    for _ in range(3000):
        cmd = drive_command(target - [x, y], th, P, settled=settled)
        settled = cmd.settled
        x, y, th = bicycle_step(x, y, th, cmd, 0.01, P.wheelbase_m)
    bearing = math.atan2(target[1] - y, target[0] - x)
    assert abs(float(wrap_pi(bearing - th))) < 0.1 or math.hypot(x + 20, y - 1) < 1.0


def test_reverse_allowed_backs_toward_a_target_behind():
    p = DriveParams(reverse_allowed=True, behind_min_mps=3.0)
    cmd = drive_command(unit(math.pi - 0.2, 1.0), 0.0, p)
    assert cmd.speed_mps < 0
    x, y, th = 0.0, 0.0, 0.0
    for _ in range(200):
        cmd = drive_command(np.array([-1.5, 0.3]) - [x, y], th, p)
        x, y, th = bicycle_step(x, y, th, cmd, 0.01, p.wheelbase_m)
    assert x < -0.5  # it backed up toward the target


def test_only_a_small_correction_behind_is_backed_to_a_large_one_is_looped_to():
    p = DriveParams(reverse_allowed=True, behind_min_mps=0.6)
    small = drive_command(unit(math.pi - 0.2, 0.2), 0.0, p)
    large = drive_command(unit(math.pi - 0.2, 1.0), 0.0, p)
    assert small.speed_mps < 0
    assert large.speed_mps == pytest.approx(p.behind_speed_mps)
    assert abs(large.steering_rad) == pytest.approx(p.max_steer_rad)
    for vec in (unit(math.pi - 0.2, 0.2), unit(math.pi - 0.2, 1.0), unit(0.3, 0.2)):
        one = drive_one(*vec, 0.0, 0.0, 0.0, False, None, p)
        batch = drive_command(vec, 0.0, p)
        assert (one.steering_rad, one.speed_mps) == pytest.approx(
            (float(batch.steering_rad), float(batch.speed_mps)))


def test_dead_band_stops_and_hysteresis_holds():
    inside = 0.5 * P.dead_band
    between = 0.5 * (P.dead_band + P.dead_band_exit)
    above = 1.5 * P.dead_band_exit
    moving = drive_command(unit(0.0, between), 0.0, P, settled=False)
    assert not moving.settled and moving.speed_mps > 0
    stop = drive_command(unit(0.0, inside), 0.0, P, settled=moving.settled)
    assert stop.settled and stop.speed_mps == 0.0 and stop.steering_rad == 0.0
    hold = drive_command(unit(0.0, between), 0.0, P, settled=stop.settled)
    assert hold.settled and hold.speed_mps == 0.0
    go = drive_command(unit(0.0, above), 0.0, P, settled=hold.settled)
    assert not go.settled and go.speed_mps > 0


def test_feed_forward_is_added_and_keeps_truck_moving_in_band():
    ff = np.array([1.0, 0.0])
    cmd = drive_command(np.zeros(2), 0.0, P, feed_forward=ff)
    assert cmd.speed_mps == pytest.approx(1.0)
    assert not cmd.settled
    cmd = drive_command(np.array([0.0, 1.0]), math.pi / 2, P, feed_forward=[0.0, 0.5])
    assert cmd.speed_mps == pytest.approx(P.speed_gain + 0.5)


def test_batch_matches_single_calls():
    rng = np.random.default_rng(3)
    vec = rng.normal(size=(64, 2))
    hdg = rng.uniform(-math.pi, math.pi, 64)
    ff = rng.normal(scale=0.3, size=(64, 2))
    settled = rng.random(64) < 0.5
    batch = drive_command(vec, hdg, P, feed_forward=ff, settled=settled)
    assert batch.steering_rad.shape == (64,)
    for i in range(64):
        one = drive_command(vec[i], hdg[i], P, feed_forward=ff[i], settled=bool(settled[i]))
        assert one.steering_rad == pytest.approx(batch.steering_rad[i])
        assert one.speed_mps == pytest.approx(batch.speed_mps[i])
        assert one.settled == bool(batch.settled[i])


def test_params_validation():
    with pytest.raises(ValueError):
        DriveParams(dead_band=0.3, dead_band_exit=0.2)
    with pytest.raises(ValueError):
        DriveParams(max_steer_rad=2.0)
    with pytest.raises(ValueError):
        DriveParams(wheelbase_m=0.0)


def test_pulse_width_eq17_with_neutral():
    servo = (1100, 1500, 1900)
    assert pulse_width(0.0, servo) == 1500
    assert pulse_width(1.0, servo) == 1900
    assert pulse_width(-1.0, servo) == 1100
    assert pulse_width(3.0, servo) == 1900
    asym = (1000, 1400, 2000)
    assert pulse_width(0.5, asym) == pytest.approx(1700)
    assert pulse_width(-0.5, asym) == pytest.approx(1200)


def test_rc_pulses_follow_rover_channel_conventions():
    steer = (1000, 1500, 2000)
    esc = (1000, 1500, 2000)
    full_right = to_rc_pulses(DriveCommand(0.5, 3.0), steer, esc, 3.0, 0.5)
    assert full_right == {1: 2000, 3: 2000}
    half_left_slow = to_rc_pulses(DriveCommand(-0.25, 0.75), steer, esc, 3.0, 0.5)
    assert half_left_slow == {1: 1250, 3: 1625}
    assert to_rc_pulses(DriveCommand.stop(), steer, esc, 3.0, 0.5) == {1: 1500, 3: 1500}
    assert to_rc_pulses(DriveCommand(0.0, -1.5), steer, esc, 3.0, 0.5)[3] == 1250
    assert to_rc_pulses(DriveCommand(9.0, 9.0), steer, esc, 3.0, 0.5) == {1: 2000, 3: 2000}
    batch = to_rc_pulses(
        DriveCommand(np.array([0.0, 0.5]), np.array([0.0, 1.5])), steer, esc, 3.0, 0.5
    )
    assert list(batch[1]) == [1500, 2000] and list(batch[3]) == [1500, 1750]


@given(st.floats(-2.0, 2.0), st.sampled_from([(1000, 1500, 2000), (1100.0, 1520.0, 1900.0)]))
def test_steering_pulse_is_the_steering_channel_of_rc_pulses(steer, servo):
    cmd = DriveCommand(steer, 1.0)
    assert steering_pulse(steer, servo, 0.5) == to_rc_pulses(cmd, servo, servo, 3.0, 0.5)[1]


@given(st.floats(-1e6, 1e6))
def test_wrap_pi_of_a_float_equals_the_array_path_and_is_half_open(a):
    one = wrap_pi(a)
    assert isinstance(one, float) and one == float(wrap_pi(np.array([a]))[0])
    assert -math.pi <= one < math.pi
    assert math.isclose(math.cos(one), math.cos(a), abs_tol=1e-6)


def test_velocity_target_points_along_front_wheels():
    ve, vn, yaw = to_velocity_target(DriveCommand(0.0, 2.0), math.pi / 2)
    assert (ve, vn) == pytest.approx((0.0, 2.0), abs=1e-12)
    assert yaw == pytest.approx(math.pi / 2)
    ve, vn, yaw = to_velocity_target(DriveCommand(0.3, 1.0), 0.0)  # right turn: clockwise
    assert yaw == pytest.approx(-0.3)
    assert vn < 0 < ve
    assert math.hypot(ve, vn) == pytest.approx(1.0)
    ve, vn, yaw = to_velocity_target(DriveCommand.stop(), 1.0)
    assert (ve, vn) == (0.0, 0.0)


def test_esc_deadband_compensation_moves_slow_commands_out_of_neutral():
    steer = (1000, 1500, 2000)
    esc = (1000, 1500, 2000)
    slow = to_rc_pulses(DriveCommand(0.0, 0.03), steer, esc, 3.0, 0.5, esc_deadband_us=25)
    assert slow[3] == 1530  # 1500 + 25 + 475 * 0.01
    back = to_rc_pulses(DriveCommand(0.0, -0.03), steer, esc, 3.0, 0.5, esc_deadband_us=25)
    assert back[3] == 1470
    assert to_rc_pulses(DriveCommand.stop(), steer, esc, 3.0, 0.5, esc_deadband_us=25)[3] == 1500
    full = to_rc_pulses(DriveCommand(0.0, 3.0), steer, esc, 3.0, 0.5, esc_deadband_us=25)
    assert full[3] == 2000


def test_only_a_neighbour_in_the_cone_of_travel_and_within_its_radius_limits():
    # facing north-east (45 deg): behind is south-west; a standing neighbour stops the truck
    h = math.pi / 4
    behind, ahead = [(-3.0, -3.0)], [(3.0, 3.0)]  # 4.24 m straight behind / ahead
    assert travel_limit(0.0, 0.0, h, True, behind, [5.0]) == 0.0
    assert travel_limit(0.0, 0.0, h, True, behind, [4.0]) == math.inf  # farther than its radius
    assert travel_limit(0.0, 0.0, h, True, ahead, [5.0]) == math.inf
    assert travel_limit(0.0, 0.0, h, False, ahead, [5.0]) == 0.0
    assert travel_limit(0.0, 0.0, h, False, behind, [5.0]) == math.inf
    assert travel_limit(0.0, 0.0, h, True, [(3.0, -3.0)], [5.0]) == math.inf  # abeam
    for off_deg, stops in ((50.0, True), (70.0, False)):  # the cone's half-angle is 60 deg
        a = math.pi + math.radians(off_deg)  # heading east: the rear points west
        limit = travel_limit(0.0, 0.0, 0.0, True, [(4 * math.cos(a), 4 * math.sin(a))], [5.0])
        assert (limit == 0.0) is stops
    assert travel_limit(0.0, 0.0, 0.0, True, [], []) == math.inf
    with pytest.raises(ValueError):
        travel_limit(0.0, 0.0, 0.0, True, behind, [])


def test_a_neighbour_moving_away_limits_the_truck_to_the_speed_that_keeps_the_gap():
    """Heading east, a neighbour 4 m ahead and 3 m to the left (36.9 deg off the nose, 5 m
    away) moving east at 2 m/s opens the gap at 2 cos(36.9) = 1.6 m/s; the truck closes at
    its speed times cos(36.9), so it may drive at 2 m/s. One coming toward it stops it."""
    assert travel_limit(0.0, 0.0, 0.0, False, [(4.0, 3.0)], [6.0], [(2.0, 0.0)]) == \
        pytest.approx(2.0)
    assert travel_limit(0.0, 0.0, 0.0, False, [(4.0, 3.0)], [6.0], [(-1.0, 0.0)]) == 0.0
    assert travel_limit(0.0, 0.0, 0.0, False, [(4.0, 3.0)], [4.0], [(-1.0, 0.0)]) == math.inf
