"""Helicopter physics: hover hand calculation, spool-up, lift-off, ground contact, crashes,
control signs, flyability, determinism and robustness."""

from __future__ import annotations

import copy
import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest

from companion.uav import ccpm
from sitl.heli import G, Helicopter, hover_point, swash_plane
from sitl.model_params import HeliParams, WindParams, load_vehicle

ROOT = Path(__file__).resolve().parents[2]
DT = 0.0025


@pytest.fixture(scope="module")
def params() -> HeliParams:
    return load_vehicle(ROOT / "configs/vehicles/maxi-joker.yaml").params


@pytest.fixture(scope="module")
def ideal(params: HeliParams) -> HeliParams:
    """The vehicle file's aircraft without ground effect, torque reaction, droop and the
    sideways tip-over rule (tests/sitl_models/test_heli_rotor_physics.py tests those)."""
    return dataclasses.replace(params, ground_effect=False, torque_reaction=False,
                               governor_headroom=0.0, tipover_lateral_speed_mps=0.0)


def mix(collective: float, roll: float, pitch: float, p: HeliParams) -> dict[int, int]:
    """Normalized collective/roll/pitch -> swash servo pulses (the contract's CCPM geometry)."""
    out = {}
    for ch, az in zip(p.swash_channels, p.servo_azimuth_deg, strict=True):
        psi = math.radians(az)
        n = collective - pitch * math.cos(psi) - roll * math.sin(psi)
        out[ch] = round(1500 + 500 * max(-1.0, min(1.0, n)))
    return out


def collective_norm(deg: float, p: HeliParams) -> float:
    mid = 0.5 * (p.collective_max_deg + p.collective_min_deg)
    return (deg - mid) / (0.5 * (p.collective_max_deg - p.collective_min_deg))


def run(h: Helicopter, seconds: float, pulses: dict[int, int]) -> None:
    for _ in range(round(seconds / DT)):
        h.step(DT, pulses)


def hover_controller(h: Helicopter, target: np.ndarray, heading: float = 0.0) -> dict[int, int]:
    """A plain PD hover controller on attitude, rate, velocity and position."""
    t = h.truth
    ch, sh = math.cos(t.heading), math.sin(t.heading)
    dx, dy = t.position[0] - target[0], t.position[1] - target[1]
    vf = t.velocity[0] * ch + t.velocity[1] * sh
    vr = t.velocity[0] * sh - t.velocity[1] * ch
    pitch_des = np.clip(0.12 * vf + 0.03 * (dx * ch + dy * sh), -0.3, 0.3)
    roll_des = np.clip(-0.12 * vr - 0.03 * (dx * sh - dy * ch), -0.3, 0.3)
    pitch = 1.6 * (t.pitch - pitch_des) + 0.15 * t.angular_rate[1]
    roll = -1.6 * (t.roll - roll_des) - 0.15 * t.angular_rate[0]
    coll = h.hover.collective_normalized + 0.15 * (target[2] - t.position[2]) - 0.2 * t.velocity[2]
    err = math.atan2(math.sin(heading - t.heading), math.cos(heading - t.heading))
    pulses = mix(coll, roll, pitch, h.params)
    pulses[h.params.tail_channel] = round(1500 - 400 * err)
    pulses[h.params.throttle_channel] = 2000
    return pulses


# ----------------------------------------------------------------------------------- hover


def test_hover_point_matches_hand_calculation(params: HeliParams) -> None:
    # Momentum + blade element theory by hand (sitl/heli.py docstring).
    m, radius, rpm, rho = 9.0, 0.9, 1350.0, 1.225
    assert (params.mass_kg, params.rotor_diameter_m / 2, params.headspeed_rpm) == (m, radius, rpm)
    omega = rpm * 2 * math.pi / 60  # 141.37 rad/s
    tip = omega * radius  # 127.23 m/s
    area = math.pi * radius**2  # 2.5447 m^2
    thrust = m * 9.80665  # 88.26 N
    c_t = thrust / (rho * area * tip**2)  # 1.749e-3
    lam = math.sqrt(c_t / 2)  # 0.02957
    sigma = 2 * 0.062 / (math.pi * radius)  # 0.04386
    theta = math.radians(5.0)
    a = 6 * c_t / (sigma * (theta - 1.5 * lam))  # 5.576 /rad
    assert omega == pytest.approx(141.37, abs=0.01)
    assert c_t == pytest.approx(1.749e-3, rel=1e-3)
    assert lam * tip == pytest.approx(math.sqrt(thrust / (2 * rho * area)), rel=1e-12)
    assert lam * tip == pytest.approx(3.763, abs=1e-3)
    assert a == pytest.approx(5.576, abs=1e-3)

    hp = hover_point(params)
    assert hp.thrust_coefficient == pytest.approx(c_t, rel=1e-12)
    assert hp.lift_slope_per_rad == pytest.approx(a, rel=1e-12)
    assert hp.collective_pulse_us == pytest.approx(1533.33, abs=0.01)

    h = Helicopter(params)
    t5, vi5 = h.rotor_thrust(theta, rpm)
    assert t5 == pytest.approx(m * G, rel=1e-4)
    assert vi5 == pytest.approx(lam * tip, rel=1e-4)
    # 8 deg: lambda from the quadratic 2 lambda^2 + (sigma a / 4) lambda - sigma a theta / 6 = 0.
    th8 = math.radians(8.0)
    k = sigma * a / 4
    lam8 = (-k + math.sqrt(k * k + 8 * sigma * a * th8 / 6)) / 4
    t8_hand = 2 * lam8**2 * rho * area * tip**2
    assert t8_hand == pytest.approx(163.1, abs=0.1)
    assert h.rotor_thrust(th8, rpm)[0] == pytest.approx(t8_hand, rel=1e-4)
    # Thrust scales with rotor speed squared at fixed inflow ratio; climb reduces it,
    # forward speed adds translational lift.
    assert h.rotor_thrust(theta, rpm, climb_mps=1.0)[0] < t5
    assert h.rotor_thrust(theta, rpm, inplane_mps=6.0)[0] > 1.1 * t5


def test_spool_up_on_throttle_ramp_reaches_governed_speed(ideal: HeliParams) -> None:
    params = ideal
    h = Helicopter(params)
    run(h, 1.0, {8: 1090})
    assert h.truth.rotor_rpm == 0.0
    rpm_at = {}
    t = 0.0
    while t < 10.0:
        thr = min(1000 + 1000 * t / 3.0, 2000)
        h.step(DT, {8: round(thr)})
        t += DT
        rpm_at[round(t, 4)] = h.truth.rotor_rpm
    assert rpm_at[3.0] < 0.6 * params.headspeed_rpm  # soft start: several seconds
    reached = min(k for k, v in rpm_at.items() if v > 0.99 * params.headspeed_rpm)
    start = params.headspeed_rpm / params.spool_rate_rpm_s
    assert start < reached < start + 2.0
    assert h.truth.rotor_rpm == pytest.approx(params.headspeed_rpm, rel=1e-3)
    assert h.truth.on_ground
    # Governed: the head speed is held against collective.
    run(h, 2.0, mix(collective_norm(4.0, params), 0, 0, params))
    assert h.truth.rotor_rpm == pytest.approx(params.headspeed_rpm, rel=1e-3)
    # Throttle cut: the rotor spins down.
    run(h, params.rotor_spin_down_tau_s, {8: 1000})
    assert h.truth.rotor_rpm == pytest.approx(params.headspeed_rpm / math.e, rel=0.01)


def test_lifts_off_at_hover_collective(ideal: HeliParams) -> None:
    params = ideal
    h = Helicopter(params)
    run(h, 8.0, {8: 2000, **mix(collective_norm(2.0, params), 0, 0, params)})
    deg = 2.0
    while h.truth.on_ground and deg < 9.0:
        deg += 0.0025
        h.step(DT, mix(collective_norm(deg, params), 0, 0, params))
    assert not h.truth.on_ground
    assert h.collective_deg == pytest.approx(5.0, abs=1.0)
    assert h.collective_deg == pytest.approx(params.hover_collective_deg, abs=0.15)
    run(h, 1.0, mix(collective_norm(6.0, params), 0, 0, params))
    assert h.truth.position[2] > 0.05
    assert h.truth.velocity[2] > 0.0


def test_hover_is_flyable_with_gusts(params: HeliParams) -> None:
    p = dataclasses.replace(params, wind=WindParams(gust_std_mps=(1.0, 1.0, 0.4)))
    h = Helicopter(p, position=(0.0, 0.0, 5.0), rotor_rpm=p.headspeed_rpm,
                   rng=np.random.default_rng(3))
    target = np.array([0.0, 0.0, 5.0])
    worst = 0.0
    for k in range(round(30.0 / DT)):
        h.step(DT, hover_controller(h, target))
        if k * DT > 10.0:
            worst = max(worst, float(np.linalg.norm(h.truth.position - target)))
    assert not h.truth.crashed
    assert worst < 4.0


# ------------------------------------------------------------------------------ control signs


def airborne(params: HeliParams) -> Helicopter:
    h = Helicopter(params, position=(0.0, 0.0, 30.0), rotor_rpm=params.headspeed_rpm)
    h.step(DT, {8: 2000, **mix(h.hover.collective_normalized, 0, 0, params)})
    return h


def test_positive_pitch_cyclic_noses_down_and_accelerates_forward(params: HeliParams) -> None:
    h = airborne(params)
    run(h, 0.5, mix(h.hover.collective_normalized, 0.0, 0.1, params))
    t = h.truth
    assert t.angular_rate[1] < 0.0 and t.pitch < 0.0
    run(h, 0.5, mix(h.hover.collective_normalized, 0.0, 0.0, params))
    assert h.truth.speed > 0.0 and h.truth.velocity[0] > 0.0  # heading 0 = east


def test_positive_roll_cyclic_rolls_right_and_accelerates_right(params: HeliParams) -> None:
    h = Helicopter(params, position=(0.0, 0.0, 30.0), heading=math.pi / 2,
                   rotor_rpm=params.headspeed_rpm)
    run(h, 0.5, {8: 2000, **mix(h.hover.collective_normalized, 0.1, 0.0, params)})
    assert h.truth.angular_rate[0] > 0.0 and h.truth.roll > 0.0
    run(h, 0.5, mix(h.hover.collective_normalized, 0.0, 0.0, params))
    assert h.truth.velocity[0] > 0.0  # facing north, right is east


def test_cyclic_commands_rate(params: HeliParams) -> None:
    h = airborne(params)
    run(h, 0.6, mix(h.hover.collective_normalized, 0.0, 0.05, params))
    # q_ss = -K theta_lon / tau_f, theta_lon = 0.05 * 7.5 deg.
    expected = -params.flap_gain * math.radians(0.05 * 7.5) / params.flap_tau_s
    assert h.truth.angular_rate[1] == pytest.approx(expected, rel=0.15)


def test_tail_yaws_through_heading_hold_gyro(ideal: HeliParams) -> None:
    params = ideal
    h = airborne(params)
    run(h, 1.0, {params.tail_channel: 1750})
    expected = 0.5 * math.radians(params.yaw_rate_max_deg_s)
    assert h.truth.angular_rate[2] == pytest.approx(expected, rel=1e-3)
    heading = h.truth.heading
    h.step(DT, {})
    assert h.truth.heading < heading  # nose right = clockwise = heading decreasing
    run(h, 1.0, {params.tail_channel: 1500})
    assert abs(h.truth.angular_rate[2]) < 1e-3


def test_swash_plane_inverts_mix_and_matches_ccpm(params: HeliParams) -> None:
    p = dataclasses.replace(params, servo_azimuth_deg=(-60.0, 60.0, 180.0))
    for c, roll, pitch in [(0.1, 0.2, -0.3), (-0.5, 0.0, 0.4), (0.0, -0.25, 0.0)]:
        servos = tuple(c - pitch * math.cos(math.radians(a)) - roll * math.sin(math.radians(a))
                       for a in p.servo_azimuth_deg)
        assert swash_plane(servos, p) == pytest.approx((c, roll, pitch), abs=1e-12)
        assert np.allclose(ccpm.mix(roll, pitch, c, p.servo_azimuth_deg), servos)
        r2, p2, c2 = ccpm.unmix(servos, p.servo_azimuth_deg)
        assert swash_plane(servos, p) == pytest.approx((c2, r2, p2), abs=1e-12)


def test_servo_delay(params: HeliParams) -> None:
    h = airborne(params)
    run(h, 0.5, {})
    start = h.collective_deg
    run(h, params.servo_delay_s, mix(collective_norm(10.0, params), 0, 0, params))
    assert h.collective_deg == pytest.approx(start + (10.0 - start) * (1 - math.exp(-1)),
                                             abs=0.1)


# ------------------------------------------------------------------------------ ground


def test_resting_on_skids_does_not_sink(params: HeliParams) -> None:
    p = dataclasses.replace(params, wind=WindParams(mean_enu_mps=(4.0, 0.0, 0.0)))
    h = Helicopter(p, position=(1.0, 2.0, 0.0), heading=0.3)
    run(h, 2.0, {})
    run(h, 10.0, {8: 2000, **mix(collective_norm(3.0, p), 0.05, -0.05, p)})
    t = h.truth
    assert t.on_ground and not t.crashed
    assert t.position.tolist() == pytest.approx([1.0, 2.0, 0.0], abs=1e-12)
    assert t.velocity.tolist() == [0.0, 0.0, 0.0]
    assert t.roll == 0.0 and t.pitch == 0.0
    assert t.heading == pytest.approx(0.3, abs=1e-12)
    assert t.rotor_rpm == pytest.approx(p.headspeed_rpm, rel=1e-3)


def test_friction_gives_way_to_a_large_side_force(params: HeliParams) -> None:
    h = Helicopter(dataclasses.replace(params, ground_friction=0.05))
    run(h, 8.0, {8: 2000, **mix(collective_norm(4.0, params), 0.0, 0.8, params)})
    t = h.truth
    assert t.on_ground and t.velocity[0] > 0.0 and t.position[2] == 0.0


def test_hard_touchdown_crashes_and_freezes(params: HeliParams) -> None:
    h = Helicopter(params, position=(0.0, 0.0, 8.0), rotor_rpm=params.headspeed_rpm)
    run(h, 6.0, {8: 2000, **mix(collective_norm(0.0, params), 0, 0, params)})
    t = h.truth
    assert t.crashed and t.on_ground
    assert h.crash_reason.startswith("hard")
    assert t.rotor_rpm == 0.0
    frozen = copy.deepcopy(t)
    run(h, 1.0, {8: 2000, **mix(1.0, 0, 0, params)})
    assert np.array_equal(h.truth.position, frozen.position)
    assert h.truth.crashed
    assert h.truth.position[2] == pytest.approx(0.0, abs=1e-9)


def test_tilted_touchdown_crashes(ideal: HeliParams) -> None:
    params = ideal
    h = Helicopter(params, position=(0.0, 0.0, 0.4), rotor_rpm=params.headspeed_rpm)
    hover = h.hover.collective_normalized
    while h.truth.roll < math.radians(40.0):
        h.step(DT, {8: 2000, **mix(hover, 0.5, 0.0, params)})
    run(h, 2.0, mix(hover, 0.0, 0.0, params))
    assert h.truth.crashed
    assert h.crash_reason.startswith("tilted touchdown")
    tilt = float(h.crash_reason.split("tilt ")[1].split(" deg")[0])
    assert tilt > params.crash_tilt_deg


def test_gentle_landing_rests_on_skids(params: HeliParams) -> None:
    h = Helicopter(params, position=(0.0, 0.0, 3.0), rotor_rpm=params.headspeed_rpm)
    target = np.array([0.0, 0.0, 3.0])
    for _ in range(round(30.0 / DT)):
        target[2] = max(target[2] - 0.5 * DT, -1.0)
        h.step(DT, hover_controller(h, target))
        if h.truth.on_ground:
            break
    t = h.truth
    assert t.on_ground and not t.crashed
    run(h, 2.0, {8: 2000, **mix(collective_norm(0.0, params), 0, 0, params)})
    assert h.truth.position[2] == 0.0 and not h.truth.crashed


# ------------------------------------------------------------------------------ robustness


def random_trace(params: HeliParams, seed: int, wind_seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    h = Helicopter(params, position=(0.0, 0.0, 20.0), rotor_rpm=params.headspeed_rpm,
                   rng=np.random.default_rng(wind_seed))
    rows = []
    for _ in range(150):
        pulses = {c: int(rng.integers(900, 2101)) for c in (1, 2, 3, 4, 8)}
        for _ in range(int(rng.integers(1, 40))):
            h.step(float(rng.uniform(0.0005, 0.02)), pulses)
        t = h.truth
        rows.append([*t.position, *t.velocity, *t.acceleration, t.roll, t.pitch, t.heading,
                     *t.angular_rate, t.rotor_rpm, t.speed, h.thrust])
    return np.array(rows)


def test_random_inputs_are_finite_and_deterministic(params: HeliParams) -> None:
    p = dataclasses.replace(params, wind=WindParams(gust_std_mps=(1.5, 1.5, 0.5)))
    a = random_trace(p, 11, 5)
    assert np.isfinite(a).all()
    assert np.array_equal(a, random_trace(p, 11, 5))
    assert not np.array_equal(a, random_trace(p, 11, 6))
    assert (a[:, 2] >= -1e-9).all()


@pytest.mark.parametrize("seed", range(4))
def test_random_inputs_from_the_ground_stay_finite(params: HeliParams, seed: int) -> None:
    rng = np.random.default_rng(100 + seed)
    h = Helicopter(params, rng=np.random.default_rng(seed))
    for _ in range(3000):
        pulses = {c: int(rng.integers(1000, 2001)) for c in (1, 2, 3, 4)}
        pulses[8] = 2000
        h.step(DT * 4, pulses)
        t = h.truth
        assert np.isfinite(t.position).all() and np.isfinite(t.angular_rate).all()
        assert t.position[2] >= -1e-9
