"""The helicopter model beyond the ideal rotor (sitl.heli, "Torque, gyro, ground effect,
coupling, tip-over"; sitl.rotor): Cheeseman-Bennett ground effect, rotor droop under load on a
fixed throttle, the torque reaction through a finite-authority gyro, the off-axis flapping and
the sideways touchdown rule, each against its formula."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import pytest

from sitl.heli import G, Helicopter
from sitl.model_params import HeliParams, load_vehicle
from sitl.rotor import ground_effect_ratio

ROOT = Path(__file__).resolve().parents[2]
DT = 0.0025


@pytest.fixture(scope="module")
def params() -> HeliParams:
    return load_vehicle(ROOT / "configs/vehicles/maxi-joker.yaml").params


def mix(collective_deg: float, roll: float, pitch: float, p: HeliParams) -> dict[int, int]:
    """Blade pitch (deg) and normalized cyclic -> swash pulses (ccpm geometry), full throttle."""
    mid = 0.5 * (p.collective_max_deg + p.collective_min_deg)
    c = (collective_deg - mid) / (0.5 * (p.collective_max_deg - p.collective_min_deg))
    out = {p.throttle_channel: 2000}
    for ch, az in zip(p.swash_channels, p.servo_azimuth_deg, strict=True):
        psi = math.radians(az)
        n = c - pitch * math.cos(psi) - roll * math.sin(psi)
        out[ch] = round(1500 + 500 * max(-1.0, min(1.0, n)))
    return out


def run(h: Helicopter, seconds: float, pulses: dict[int, int]) -> None:
    for _ in range(round(seconds / DT)):
        h.step(DT, pulses)


@pytest.mark.parametrize(("z_over_r", "ratio"), [
    (0.5, 4.0 / 3.0), (2.0 / 3.0, 1.0 / (1.0 - 0.140625)), (1.0, 1.0 / (1.0 - 0.0625)),
    (2.0, 1.0 / (1.0 - 0.015625)), (0.3, 4.0 / 3.0)])
def test_ground_effect_ratio_is_cheeseman_bennett(z_over_r, ratio):
    """T_IGE / T_OGE = 1 / (1 - (R / 4z)^2), held at z/R = 0.5 below (the pole is at 0.25)."""
    assert ground_effect_ratio(z_over_r * 0.9, 0.9) == pytest.approx(ratio, rel=1e-12)


def test_ground_effect_fades_with_airspeed():
    """With V / v_i = 1 the (R / 4z)^2 term halves (Cheeseman-Bennett's forward-flight form)."""
    assert ground_effect_ratio(0.9, 0.9, 3.76, 3.76) == pytest.approx(1.0 / (1.0 - 0.0625 / 2.0))
    assert ground_effect_ratio(0.9, 0.9, 40.0, 3.76) < 1.001


def test_lifts_off_in_ground_effect_at_the_collective_cheeseman_bennett_predicts(params):
    """On its skids the hub is 0.6 m up (z/R = 0.67, ratio 1.164): the heli leaves the ground
    at the blade pitch whose out-of-ground-effect thrust is m g / 1.164, ~0.5 deg below the
    5-degree hover."""
    h = Helicopter(params)
    run(h, 8.0, mix(2.0, 0.0, 0.0, params))
    weight = params.mass_kg * G
    ratio = ground_effect_ratio(params.skid_height_m + params.hub_above_cg_m,
                                0.5 * params.rotor_diameter_m)
    lo, hi = 2.0, 5.0
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        if h.rotor_thrust(math.radians(mid), params.headspeed_rpm)[0] * ratio < weight:
            lo = mid
        else:
            hi = mid
    deg = 3.5
    while h.truth.on_ground and deg < 6.0:
        deg += 0.0005
        h.step(DT, mix(deg, 0.0, 0.0, params))
    assert h.collective_deg == pytest.approx(lo, abs=0.05)
    assert lo < params.hover_collective_deg - 0.4


def test_head_speed_droops_under_load_beyond_the_governor_headroom(params):
    """Fixed full throttle: the hover is within the governor's headroom (1.1 x the nominal
    hover torque) and holds 1350 rpm; a climb on 3 deg more collective loads the rotor beyond
    it and the speed falls to ``Omega_0 (1 - droop (Q / (H Q_0) - 1))``. The ideal governor
    (headroom 0) holds the speed under the same load."""
    h = Helicopter(params, position=(0.0, 0.0, 50.0), rotor_rpm=params.headspeed_rpm)
    run(h, 2.0, mix(params.hover_collective_deg, 0.0, 0.0, params))
    assert h.rotor_rpm == pytest.approx(params.headspeed_rpm, rel=2e-3)
    assert h.torque_nm == pytest.approx(h.hover_torque_nm, rel=0.05)
    run(h, 3.0, mix(params.hover_collective_deg + 3.0, 0.0, 0.0, params))
    load = h.torque_nm / (params.governor_headroom * h.hover_torque_nm)
    assert load > 1.1
    expected = params.headspeed_rpm * (1.0 - params.motor_droop * (load - 1.0))
    assert h.rotor_rpm == pytest.approx(expected, rel=2e-3)
    assert h.rotor_rpm < params.headspeed_rpm * 0.995
    ideal = Helicopter(dataclasses.replace(params, governor_headroom=0.0),
                       position=(0.0, 0.0, 50.0), rotor_rpm=params.headspeed_rpm)
    run(ideal, 3.0, mix(params.hover_collective_deg + 3.0, 0.0, 0.0, params))
    assert ideal.rotor_rpm == pytest.approx(params.headspeed_rpm, rel=1e-3)


def test_hover_torque_is_the_power_hand_calculation(params):
    """382 W induced (1.15 x 88.26 N x 3.763 m/s) + 387 W profile at 141.37 rad/s: 5.44 N m."""
    h = Helicopter(params)
    assert h.hover_torque_nm == pytest.approx((1.15 * 88.26 * 3.763 + 387.0) / 141.37, rel=0.01)


def test_collective_step_yaws_until_the_gyro_catches_the_torque(params):
    """Tail neutral: more collective, more torque, the fuselage yaws nose left (r < 0) until
    the heading-hold integrator has caught up; then the rate is zero again."""
    h = Helicopter(params, position=(0.0, 0.0, 50.0), rotor_rpm=params.headspeed_rpm)
    run(h, 1.0, mix(params.hover_collective_deg, 0.0, 0.0, params))
    assert abs(h.truth.angular_rate[2]) < 1e-3
    worst = 0.0
    for _ in range(round(4.0 / DT)):
        h.step(DT, mix(params.hover_collective_deg + 2.0, 0.0, 0.0, params))
        worst = min(worst, float(h.truth.angular_rate[2]))
    assert worst < -0.02
    assert abs(h.truth.angular_rate[2]) < 2e-3


def test_tail_authority_short_of_the_torque_spins_the_heli(params):
    """A tail that can give 5 rad/s^2 against a torque of Q / I_zz ~ 9 rad/s^2: it turns nose
    left at a growing rate whatever the gyro does."""
    weak = dataclasses.replace(params, tail_authority_rad_s2=5.0)
    h = Helicopter(weak, position=(0.0, 0.0, 50.0), rotor_rpm=params.headspeed_rpm)
    run(h, 1.0, mix(params.hover_collective_deg, 0.0, 0.0, params))
    rate = (5.0 - h.torque_nm / params.yaw_inertia_kgm2)
    assert h.truth.angular_rate[2] == pytest.approx(rate * 1.0, rel=0.1)


def test_the_tail_rotor_pushes_the_level_heli_sideways(params):
    """Hover, level, held: the tail's thrust Q / l_tail accelerates it left (body y), the
    reason the hover leans ~3.4 deg into it (ArduPilot's hover_lean 3.2 deg)."""
    h = Helicopter(params, position=(0.0, 0.0, 50.0), rotor_rpm=params.headspeed_rpm)
    h.step(DT, mix(params.hover_collective_deg, 0.0, 0.0, params))
    h.step(DT, {})
    side = h.hover_torque_nm / params.tail_arm_m / params.mass_kg
    # Heading 0 (east): the body's left is north.
    assert h.truth.acceleration[1] == pytest.approx(side, rel=0.05)
    assert math.degrees(math.atan(side / G)) == pytest.approx(3.4, abs=0.1)


def test_off_axis_flapping_is_the_coupling(params):
    """On the skids (fuselage held), forward cyclic alone: the disc settles at
    ``a1 = K lon / (1 + c^2)``, ``b1 = -c K lon / (1 + c^2)``."""
    h = Helicopter(params)
    run(h, 8.0, mix(0.0, 0.0, 0.0, params))
    run(h, 1.0, mix(0.0, 0.0, 0.2, params))
    c, k_lon = params.flap_coupling, params.flap_gain * math.radians(0.2 * 7.5)
    assert h._a1 == pytest.approx(k_lon / (1.0 + c * c), rel=1e-3)
    assert h._b1 == pytest.approx(-c * k_lon / (1.0 + c * c), rel=1e-3)


@pytest.mark.parametrize(("sideways", "crash"), [(1.5, True), (0.5, False)])
def test_touching_down_sideways_rolls_over(params, sideways, crash):
    """A gentle sink (0.3 m/s) onto the skids while sliding across them at 1.5 m/s is a
    roll-over (``tipover_lateral_speed_mps`` 1.0); at 0.5 m/s it rests."""
    h = Helicopter(params, position=(0.0, 0.0, 0.05), rotor_rpm=params.headspeed_rpm)
    h._vn, h._vd = -sideways, 0.3          # heading east: right is south
    for _ in range(round(1.0 / DT)):
        h.step(DT, mix(2.0, 0.0, 0.0, params))
        if h.truth.on_ground:
            break
    assert h.truth.on_ground and h.truth.crashed is crash
    if crash:
        assert h.crash_reason.startswith("sideways touchdown")
