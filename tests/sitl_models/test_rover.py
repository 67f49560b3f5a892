"""Rover physics: turning radius, speed response, stop, brake and reverse, determinism."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from sitl.model_params import RoverParams, load_vehicle
from sitl.rover import Rover

ROOT = Path(__file__).resolve().parents[2]
DT = 0.0025


@pytest.fixture(scope="module")
def params() -> RoverParams:
    return load_vehicle(ROOT / "configs/vehicles/emaxx.yaml").params


def run(rover: Rover, seconds: float, pulses: dict[int, int]) -> None:
    for _ in range(round(seconds / DT)):
        rover.step(DT, pulses)


def fit_circle(xy: np.ndarray) -> tuple[float, float, float]:
    """Least-squares (Kasa) circle fit: centre x, centre y, radius."""
    a = np.column_stack([2 * xy[:, 0], 2 * xy[:, 1], np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    cx, cy, c = np.linalg.lstsq(a, b, rcond=None)[0]
    return cx, cy, math.sqrt(c + cx * cx + cy * cy)


@pytest.mark.parametrize(("steer_pw", "thr_pw"), [(2000, 1600), (1250, 1650), (1800, 1575)])
def test_turning_radius_matches_bicycle_model(params: RoverParams, steer_pw: int,
                                              thr_pw: int) -> None:
    rover = Rover(params)
    run(rover, 5.0, {1: steer_pw, 3: thr_pw})
    pts = []
    for _ in range(2000):
        rover.step(DT, {})
        pts.append(rover.truth.position[:2].copy())
    _, _, radius = fit_circle(np.array(pts))
    delta = (steer_pw - 1500) / 500 * math.radians(params.max_steer_deg)
    expected = params.wheelbase_m / math.tan(abs(delta))
    assert radius == pytest.approx(expected, rel=0.05)
    # Steering right (pulse > 1500) turns clockwise: heading decreases, body yaw rate r > 0.
    assert math.copysign(1.0, rover.truth.angular_rate[2]) == math.copysign(1.0, steer_pw - 1500)


def test_grip_limit_understeers_at_speed(params: RoverParams) -> None:
    rover = Rover(params)
    run(rover, 6.0, {1: 2000, 3: 1800})
    t = rover.truth
    lat = abs(t.speed * t.angular_rate[2])
    assert lat == pytest.approx(params.lateral_accel_max_mps2, rel=1e-6)


def test_speed_first_order_response(params: RoverParams) -> None:
    p = dataclasses.replace(params, max_accel_mps2=1e3)
    rover = Rover(p)
    u = (1700 - 1500 - p.esc_deadband_us) / (500 - p.esc_deadband_us)
    target = u * p.max_speed_fwd_mps
    run(rover, p.speed_tau_s, {3: 1700})
    assert rover.truth.speed == pytest.approx(target * (1 - math.exp(-1)), rel=0.02)
    run(rover, 5 * p.speed_tau_s, {})
    assert rover.truth.speed == pytest.approx(target, rel=0.01)
    # Straight line along the initial heading.
    assert rover.truth.position[1] == pytest.approx(0.0, abs=1e-9)


def test_full_throttle_reaches_max_speed_and_accel_limited(params: RoverParams) -> None:
    rover = Rover(params, heading=math.pi / 2)
    rover.step(DT, {3: 2000})
    assert rover.truth.acceleration[1] == pytest.approx(params.max_accel_mps2, rel=1e-6)
    run(rover, 8.0, {})
    t = rover.truth
    assert t.speed == pytest.approx(params.max_speed_fwd_mps, rel=0.01)
    assert t.velocity[1] == pytest.approx(t.speed, rel=1e-9)


def test_neutral_stops_in_finite_time(params: RoverParams) -> None:
    rover = Rover(params)
    run(rover, 6.0, {3: 1800})
    v0 = rover.truth.speed
    expected = params.coast_tau_s * math.log(1 + v0 / (params.coast_tau_s
                                                       * params.coast_decel_mps2))
    t = 0.0
    while rover.truth.speed > 0.0:
        rover.step(DT, {3: 1500})
        t += DT
        assert t < 5.0
    assert t == pytest.approx(expected, abs=0.02)
    x = rover.truth.position[0]
    run(rover, 2.0, {})
    assert rover.truth.speed == 0.0
    assert rover.truth.position[0] == x


def test_reverse_while_moving_forward_brakes_then_reverses(params: RoverParams) -> None:
    rover = Rover(params)
    run(rover, 4.0, {3: 1750})
    v0 = rover.truth.speed
    rover.step(DT, {3: 1000})
    assert rover.truth.acceleration[0] == pytest.approx(-params.brake_decel_mps2, rel=1e-6)
    t = DT
    while rover.truth.speed > 0.0:
        rover.step(DT, {})
        t += DT
    assert t == pytest.approx(v0 / params.brake_decel_mps2, abs=2 * DT)
    run(rover, 4.0, {})
    assert rover.truth.speed == pytest.approx(-params.max_speed_rev_mps, rel=0.02)
    assert rover.truth.position[0] < 0.0 or rover.truth.velocity[0] < 0.0


def test_double_tap_reverse(params: RoverParams) -> None:
    rover = Rover(dataclasses.replace(params, reverse_requires_neutral=True))
    run(rover, 3.0, {3: 1750})
    run(rover, 3.0, {3: 1200})
    assert rover.truth.speed == 0.0
    run(rover, 0.2, {3: 1500})
    run(rover, 3.0, {3: 1200})
    assert rover.truth.speed < -1.0


def test_steering_servo_rate_limit(params: RoverParams) -> None:
    rover = Rover(params)
    rover.step(0.01, {1: 2000})
    assert rover.steering_angle == pytest.approx(math.radians(params.steer_rate_deg_s) * 0.01)
    run(rover, 1.0, {})
    assert rover.steering_angle == pytest.approx(math.radians(params.max_steer_deg))


def test_long_step_is_substepped(params: RoverParams) -> None:
    a, b = Rover(params), Rover(params)
    pulses = {1: 1700, 3: 1800}
    for _ in range(100):
        a.step(0.1, pulses)
    for _ in range(1000):
        b.step(0.01, pulses)
    assert np.allclose(a.truth.position, b.truth.position, atol=1e-6)


def test_deterministic_and_finite_under_random_inputs(params: RoverParams) -> None:
    def trace(seed: int) -> np.ndarray:
        rng = np.random.default_rng(seed)
        rover = Rover(params, position=(3.0, -2.0, 0.0), heading=1.0)
        out = []
        for _ in range(200):
            pulses = {1: int(rng.integers(900, 2101)), 3: int(rng.integers(900, 2101))}
            for _ in range(int(rng.integers(1, 60))):
                rover.step(float(rng.uniform(0.0005, 0.03)), pulses)
            t = rover.truth
            out.append([*t.position, *t.velocity, *t.acceleration, t.heading, t.speed,
                        *t.angular_rate])
        return np.array(out)

    a, b = trace(7), trace(7)
    assert np.isfinite(a).all()
    assert np.array_equal(a, b)
    assert np.all(np.abs(a[:, 9]) <= params.max_speed_fwd_mps + 1e-9)


def test_starts_stopped_at_given_pose(params: RoverParams) -> None:
    rover = Rover(params, position=(1.0, 2.0, 5.0), heading=0.5)
    run(rover, 1.0, {})
    t = rover.truth
    assert t.position.tolist() == [1.0, 2.0, 0.0]
    assert t.heading == 0.5
    assert t.speed == 0.0
    assert t.on_ground and not t.crashed and t.rotor_rpm == 0.0
