"""Valid configs load into typed, frozen objects with the documented defaults."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from companion.config import (
    ConfigErrors,
    FormationConfig,
    UavConfig,
    UgvConfig,
    get_kind,
    known_kinds,
    load_config,
)
from companion.config.check import check_files, run_check

HERE = Path(__file__).resolve().parent
VALID = HERE / "valid"
ROOT = HERE.parents[1]
CONFIGS = ROOT / "configs"


def test_beta_ugv_defaults_are_the_safe_ones() -> None:
    cfg = load_config(VALID / "ugv-beta.yaml")
    assert isinstance(cfg, UgvConfig)
    assert (cfg.vehicle.sysid, cfg.vehicle.name, cfg.role) == (12, "beta-truck", "beta")
    assert cfg.links.vehicle.connection == "/dev/ttyAMA0,921600"
    assert (cfg.links.vehicle.gcs_sysid, cfg.links.vehicle.component_id) == (255, 191)
    assert cfg.links.vehicle.timeout_s == 1.0
    bus = cfg.links.bus
    assert bus.bind == "0.0.0.0:14600" and bus.send_to == ("192.168.10.255:14600",)
    assert (bus.position_rate_hz, bus.heartbeat_rate_hz, bus.signing) == (10.0, 1.0, None)
    assert (cfg.leader.sysid, cfg.leader.timeout_s) == (11, 1.0)
    assert isinstance(cfg.formation, FormationConfig)
    assert (cfg.formation.r_star, cfg.formation.eps, cfg.formation.tangential) == (10, 1e-3, "ccw")
    drive = cfg.drive
    assert (drive.output, drive.steering_channel, drive.throttle_channel) == ("rc_override", 1, 3)
    assert drive.steering_pwm.as_tuple() == (1000, 1500, 2000)
    assert cfg.convoy is None and cfg.field.origin.alt == 0.0
    assert (cfg.failsafe.gps_max_jump_m, cfg.failsafe.peer_timeout_s) == (5.0, 1.0)
    assert cfg.logging.level == "INFO"
    with pytest.raises(ValueError):
        cfg.role = "convoy"  # type: ignore[misc]


def test_convoy_ugv_with_inline_formation_and_mixed_waypoints() -> None:
    cfg = load_config(VALID / "ugv-convoy.yaml")
    assert cfg.formation.r_star == 7 and cfg.formation.kind == "formation"
    convoy = cfg.convoy
    assert [w.is_geodetic for w in convoy.waypoints] == [False, False, True]
    assert (convoy.waypoints[1].x, convoy.waypoints[1].y) == (50.5, 0)
    assert convoy.waypoints[2].lat == -33.8995
    assert (convoy.speed_mps, convoy.lead, convoy.members) == (1.5, True, (14, 15))
    assert (convoy.clearance_m, convoy.min_semi_axis_m) == (2.5, 3.0)
    assert cfg.links.bus.signing.passphrase == "correct horse battery"
    assert cfg.links.bus.signing.timestamp_file is None
    assert cfg.drive.output == "guided"


def test_alpha_uav_defaults_and_resolved_rule_bases() -> None:
    cfg = load_config(VALID / "uav-alpha.yaml")
    assert isinstance(cfg, UavConfig) and cfg.role == "alpha" and cfg.leader is None
    servos = cfg.airframe.servos
    channels = [getattr(servos, n).channel for n in ("swash1", "swash2", "swash3", "tail")]
    assert channels + [servos.throttle.channel] == [1, 2, 3, 4, 8]
    assert cfg.swash.azimuths_deg == (0.0, 120.0, 240.0)
    assert (cfg.throttle.flight, cfg.throttle.idle) == (1750, 1000)
    assert cfg.rule_bases.yaw == CONFIGS / "fuzzy" / "maxi-joker.yaml"
    plan = cfg.flight_plan
    assert plan.waypoints == ((0, 0, 4), (10, 5, 6)) and plan.land is True
    assert (plan.takeoff_altitude_m, plan.acceptance_radius_m, plan.hold_s) == (4, 1.0, 5.0)


def test_beta_uav_servo_layout() -> None:
    cfg = load_config(VALID / "uav-beta.yaml")
    swash1 = cfg.airframe.servos.swash1
    assert (swash1.min, swash1.neutral, swash1.max, swash1.reversed) == (1100, 1520, 1900, True)
    assert cfg.airframe.servos.throttle.channel == 5
    assert cfg.leader.timeout_s == 2 and cfg.swash.azimuths_deg == (180, 300, 60)


def test_valid_fixtures_pass_check_together() -> None:
    assert check_files([VALID]) == (5, [])


def test_drive_defaults_match_drive_params() -> None:
    drive = pytest.importorskip("companion.ugv.drive")
    assert UgvConfig.model_fields["drive"].default.to_params() == drive.DriveParams()


def test_formation_to_params() -> None:
    formation = pytest.importorskip("companion.formation")
    params = load_config(CONFIGS / "formation" / "table1.yaml").to_params()
    assert params == formation.FormationParams.table1()


def test_fleet_for_the_field_experiment() -> None:
    names = ("uav-1", "ugv-2", "ugv-3", "ugv-4")
    fleet = {name: load_config(CONFIGS / "fleet" / f"{name}.yaml") for name in names}
    alpha = fleet["uav-1"]
    assert (alpha.role, alpha.vehicle.sysid) == ("alpha", 1)
    assert alpha.formation == load_config(CONFIGS / "formation" / "table1.yaml")
    for sysid in (2, 3, 4):
        ugv = fleet[f"ugv-{sysid}"]
        assert (ugv.role, ugv.vehicle.sysid, ugv.leader.sysid) == ("beta", sysid, 1)
        assert ugv.links.bus.signing.link_id == sysid
    connections = {c.links.vehicle.connection for c in fleet.values()}
    binds = {c.links.bus.bind for c in fleet.values()}
    assert len(connections) == len(binds) == 4
    assert all(c.startswith("udpout:127.0.0.1:") for c in connections)
    assert {c.links.bus.send_to for c in fleet.values()} == {("127.0.0.1:14600",)}


def _registered(path: Path) -> bool:
    try:
        return load_config(path) is not None
    except ConfigErrors as exc:
        return not any(e.field == "kind" and "unknown kind" in e.message for e in exc.errors)


def test_run_check_passes_on_configs(capsys: pytest.CaptureFixture[str]) -> None:
    files = [p for p in sorted(CONFIGS.rglob("*.yaml")) if _registered(p)]
    assert {"table1.yaml", "uav-1.yaml", "ugv-2.yaml"} <= {p.name for p in files}
    assert run_check(files) == 0
    assert f"{len(files)} config files valid" in capsys.readouterr().out


def test_fleet_is_self_contained(tmp_path: Path) -> None:
    """The fleet and formation files check together wherever they are copied."""
    for part in ("fleet", "formation", "fuzzy"):
        shutil.copytree(CONFIGS / part, tmp_path / part)
    assert check_files([tmp_path / "fleet", tmp_path / "formation"])[1] == []


def test_builtin_kinds_are_registered() -> None:
    assert {"formation", "ugv", "uav"} <= set(known_kinds())
    assert get_kind("ugv") is UgvConfig
