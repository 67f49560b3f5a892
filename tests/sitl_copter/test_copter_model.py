"""sitl.copter.Copter: the notional position-controlled UAV's response, limits and contacts."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from sitl.copter import Copter
from sitl.model_params import CopterParams, ModelParamsError, WindParams, create_model, load_vehicle

REPO = Path(__file__).resolve().parents[2]
DT = 0.02


def fly(c: Copter, seconds: float, dt: float = DT) -> None:
    for _ in range(int(round(seconds / dt))):
        c.step(dt, {})


def airborne(params: CopterParams | None = None, z: float = 10.0, **kw) -> Copter:
    return Copter(params or CopterParams(**kw), position=(0.0, 0.0, z))


def test_notional_uav_yaml_builds_a_copter():
    cfg = load_vehicle(REPO / "configs/vehicles/notional-uav.yaml")
    assert cfg.model == "copter"
    model = create_model(cfg, position=(1.0, 2.0, 0.0), heading=0.5,
                         rng=np.random.default_rng(0))
    assert isinstance(model, Copter)
    t = model.truth
    assert t.on_ground and not t.crashed and t.rotor_rpm == 0.0
    assert np.allclose(t.position, [1.0, 2.0, 0.0]) and t.heading == pytest.approx(0.5)


def test_params_are_validated():
    with pytest.raises(ValueError, match="velocity_tau_s"):
        CopterParams(velocity_tau_s=0.0)
    from sitl.model_params import parse_vehicle

    with pytest.raises(ModelParamsError, match="params.max_speed_mps"):
        parse_vehicle("kind: vehicle_model\nmodel: copter\nparams:\n  max_speed_mps: -1\n")


def test_first_order_velocity_response():
    """Small steps stay below the acceleration limit: v(t) = v* (1 - exp(-t / tau))."""
    tau = 0.5
    c = airborne(velocity_tau_s=tau, max_accel_mps2=50.0)
    c.set_velocity_target((1.0, 0.0, 0.0), altitude=10.0)
    fly(c, tau)
    assert c.truth.velocity[0] == pytest.approx(1.0 - math.exp(-1.0), abs=0.02)
    fly(c, 5 * tau)
    assert c.truth.velocity[0] == pytest.approx(1.0, abs=0.01)
    assert c.truth.position[2] == pytest.approx(10.0, abs=0.01)


def test_speed_and_acceleration_limits():
    c = airborne(max_speed_mps=6.0, max_accel_mps2=3.0)
    c.set_velocity_target((20.0, 20.0, 0.0), altitude=10.0)
    peak = 0.0
    for _ in range(400):
        c.step(DT, {})
        a = c.truth.acceleration
        peak = max(peak, math.hypot(a[0], a[1]))
    assert peak <= 3.0 + 1e-9
    v = c.truth.velocity
    assert math.hypot(v[0], v[1]) == pytest.approx(6.0, rel=0.01)
    assert math.atan2(v[1], v[0]) == pytest.approx(math.pi / 4, abs=1e-6)


def test_tilt_matches_the_acceleration():
    c = airborne(max_accel_mps2=3.0)
    c.set_velocity_target((10.0, 0.0, 0.0), altitude=10.0)
    fly(c, 0.5)
    t = c.truth
    assert t.pitch == pytest.approx(-math.atan2(3.0, 9.80665), abs=0.02)  # nose down
    assert abs(t.roll) < 1e-6


def test_altitude_hold_and_climb_limits():
    c = Copter(CopterParams(max_climb_mps=2.5), position=(0.0, 0.0, 0.0))
    c.set_motors(True)
    c.set_velocity_target((0.0, 0.0, 0.0), altitude=20.0)
    climb = 0.0
    for _ in range(int(20 / DT)):
        c.step(DT, {})
        climb = max(climb, c.truth.velocity[2])
    assert climb <= 2.5 + 1e-9
    assert not c.truth.on_ground
    assert c.truth.position[2] == pytest.approx(20.0, abs=0.05)


def test_steady_wind_is_trimmed_and_gusts_make_it_drift():
    steady = airborne(CopterParams(wind=WindParams(mean_enu_mps=(5.0, 0.0, 0.0))))
    steady.set_velocity_target((0.0, 0.0, 0.0), altitude=10.0)
    fly(steady, 2.0)
    early = abs(steady.truth.velocity[0])
    fly(steady, 30.0)
    assert early > 0.2  # the wind pushes it before the integrator catches up
    assert abs(steady.truth.velocity[0]) < 0.02
    gusty = Copter(CopterParams(wind=WindParams(gust_std_mps=(2.0, 2.0, 0.0))),
                   position=(0.0, 0.0, 10.0), rng=np.random.default_rng(3))
    gusty.set_velocity_target((0.0, 0.0, 0.0), altitude=10.0)
    drift = 0.0
    for _ in range(int(60 / DT)):
        gusty.step(DT, {})
        drift = max(drift, math.hypot(*gusty.truth.position[:2]))
    assert 0.05 < drift < 5.0


def test_ground_contact_takeoff_landing_and_crash():
    c = Copter(CopterParams(), position=(0.0, 0.0, 0.0))
    c.set_velocity_target((3.0, 0.0, 0.0))  # motors off: nothing moves
    fly(c, 1.0)
    assert c.truth.on_ground and np.allclose(c.truth.position, 0.0)
    c.set_motors(True)
    fly(c, 1.0)  # a horizontal command alone does not lift it off
    assert c.truth.on_ground and np.allclose(c.truth.position, 0.0)
    assert c.truth.rotor_rpm > 0
    c.set_velocity_target((0.0, 0.0, 1.0))
    fly(c, 3.0)
    assert not c.truth.on_ground and c.truth.position[2] > 1.0
    c.set_velocity_target((0.0, 0.0, -1.5))
    fly(c, 10.0)
    assert c.truth.on_ground and not c.truth.crashed and c.truth.position[2] == 0.0
    falling = airborne(z=20.0)
    falling.set_motors(False)
    fly(falling, 5.0)
    assert falling.truth.crashed and falling.truth.on_ground
    assert falling.truth.rotor_rpm == 0.0


def test_heading_turns_at_the_yaw_rate_limit():
    c = airborne(yaw_rate_max_deg_s=90.0)
    c.set_velocity_target((0.0, 0.0, 0.0), altitude=10.0, heading=math.pi / 2)
    fly(c, 0.5)
    assert c.truth.heading == pytest.approx(math.radians(45.0), abs=1e-6)
    assert c.truth.angular_rate[2] == pytest.approx(-math.radians(90.0))  # FRD r: CCW is -
    fly(c, 1.0)
    assert c.truth.heading == pytest.approx(math.pi / 2)
    assert c.truth.angular_rate[2] == 0.0
