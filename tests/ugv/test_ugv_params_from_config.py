"""UgvCoreParams.from_config maps the typed YAML config (companion.config) onto the core."""

from __future__ import annotations

import math
from pathlib import Path

import pytest
from ugv_helpers import own_state

from companion.config import load_config
from companion.ugv.core import UgvCore, UgvCoreParams, UgvState

REPO = Path(__file__).resolve().parents[2]

CONVOY = """\
kind: ugv
role: convoy
vehicle: {sysid: 21, name: truck-21}
field:
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}
links:
  vehicle: {connection: "udpout:127.0.0.1:14571"}
  bus: {bind: "127.0.0.1:14621", send_to: ["127.0.0.1:14600"]}
formation:
  {r_star: 7.0, gamma: 0.5, kappa: 1.0, dr_in: 3.0, dr_out: 4.0, dr_avoid: 5.0, eps: 0.0001,
   tangential: cw}
convoy:
  waypoints: [[0, 0], [40, 0], {lat: 47.3980, lon: 8.5460}]
  speed_mps: 2.0
  lead: true
  members: [22, 23]
  clearance_m: 2.5
  min_semi_axis_m: 4.0
failsafe: {gps_max_jump_m: 4.0, peer_timeout_s: 1.5}
"""


def test_fleet_beta_config_maps_onto_core_params():
    cfg = load_config(REPO / "configs" / "fleet" / "ugv-2.yaml")
    p = UgvCoreParams.from_config(cfg)
    assert p.sysid == cfg.vehicle.sysid and p.role == "beta"
    assert p.leader_sysid == cfg.leader.sysid and p.leader_timeout == cfg.leader.timeout_s
    assert p.drive.max_steer_rad == pytest.approx(math.radians(cfg.drive.max_steer_deg))
    assert p.formation.r_star == 7.0 and p.tangential == "rear"
    assert p.gps_margin_m == cfg.failsafe.gps_max_jump_m
    UgvCore(p)


def test_convoy_config_with_geodetic_waypoint(tmp_path):
    path = tmp_path / "convoy.yaml"
    path.write_text(CONVOY)
    cfg = load_config(path)
    with pytest.raises(ValueError, match="to_enu"):
        UgvCoreParams.from_config(cfg)
    p = UgvCoreParams.from_config(cfg, to_enu=lambda lat, lon: (30.0, 25.0))
    assert p.waypoints == ((0.0, 0.0), (40.0, 0.0), (30.0, 25.0))
    assert p.convoy_lead and p.members == (22, 23)
    assert (p.clearance_m, p.min_semi_axis_m, p.convoy_speed_mps) == (2.5, 4.0, 2.0)
    assert p.broadcast_tangential == "cw" and p.peer_timeout == 1.5 and p.gps_margin_m == 4.0
    out = UgvCore(p).step(0.0, own_state(0.0, 0.0, 0.0), {}, None)
    assert out.state == UgvState.CONVOY
    assert out.formation_to_broadcast is not None
    assert out.formation_to_broadcast.tangential == "cw"


def test_a_null_loop_speed_is_the_fastest_full_lock_turn_the_lateral_limit_allows():
    from companion.config.ugv import DriveConfig

    limited = DriveConfig(behind_speed_mps=None, max_lateral_accel_mps2=4.0)
    v = limited.to_params().behind_speed_mps
    # v^2 tan(30 deg) / 0.335 m = 4 m/s^2 at full lock
    assert v * v * math.tan(math.radians(30.0)) / 0.335 == pytest.approx(4.0)
    assert DriveConfig(behind_speed_mps=None, max_speed_mps=1.0).loop_speed() == 1.0
    assert DriveConfig(behind_speed_mps=None, max_lateral_accel_mps2=None).loop_speed() == 3.0
    assert DriveConfig(behind_speed_mps=0.6).to_params().behind_speed_mps == 0.6
    assert limited.to_params().behind_min_mps == 0.0
    assert DriveConfig(behind_speed_mps=None, behind_min_mps=None).to_params().behind_min_mps == v
