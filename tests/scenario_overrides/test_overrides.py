"""``overrides:`` in a scenario: which vehicles an entry selects, which config a path reaches
(daemon, its formation file, or the vehicle model), and every error named by file, line and
dotted path."""

from __future__ import annotations

from pathlib import Path

import pytest
from overrides_helpers import CONFIGS, FLEET, line, problems, vehicles, write

from companion.config import load_config
from companion.config.errors import display_path


def _with(tmp_path: Path, overrides: str) -> Path:
    return write(tmp_path, FLEET + "overrides:\n" + overrides)


def test_by_role_reaches_the_formation_file_of_each_beta(tmp_path: Path) -> None:
    got = vehicles(_with(tmp_path, "  - {set: {formation.r_star: 9.5}, role: beta}\n"))
    table1 = load_config(CONFIGS / "formation" / "table1.yaml")
    assert table1.r_star == 7.0
    for sysid in (2, 3, 4):
        formation = got[sysid].config.formation
        assert formation.r_star == 9.5
        assert formation.model_dump(exclude={"r_star"}) == table1.model_dump(exclude={"r_star"})
    assert got[1].config.formation == table1


def test_by_sysid_sets_one_vehicle(tmp_path: Path) -> None:
    got = vehicles(_with(tmp_path, "  - {set: {drive.max_speed_mps: 1.0}, sysid: 3}\n"))
    assert {s: v.config.drive.max_speed_mps for s, v in got.items() if s != 1} == {
        2: 3.0, 3: 1.0, 4: 3.0}


def test_without_selector_sets_every_vehicle(tmp_path: Path) -> None:
    got = vehicles(_with(tmp_path, "  - set: {failsafe.peer_timeout_s: 2.5, loop_rate_hz: 25}\n"))
    assert {v.config.failsafe.peer_timeout_s for v in got.values()} == {2.5}
    assert {v.config.loop_rate_hz for v in got.values()} == {25}


def test_params_and_sensors_set_the_vehicle_model_not_the_daemon(tmp_path: Path) -> None:
    plain = vehicles(write(tmp_path, FLEET, "plain.yaml"))
    got = vehicles(_with(tmp_path, (
        "  - set: {sensors.gps.rate_hz: 2.0, params.max_speed_fwd_mps: 7.0}\n"
        "    role: beta\n"
        "  - {set: {params.mass_kg: 9.5}, role: alpha}\n")))
    for sysid in (2, 3, 4):
        assert got[sysid].model.sensors.gps.rate_hz == 2.0
        assert got[sysid].model.params.max_speed_fwd_mps == 7.0
        assert got[sysid].model.params.wheelbase_m == plain[sysid].model.params.wheelbase_m
        assert got[sysid].config == plain[sysid].config
    assert got[1].model.params.mass_kg == 9.5
    assert got[1].model.sensors == plain[1].model.sensors


def test_the_gps_class_is_set_per_vehicle(tmp_path: Path) -> None:
    plain = vehicles(write(tmp_path, FLEET, "plain.yaml"))
    assert {s: v.model.sensors.gps.class_ for s, v in plain.items()} == {
        1: "standard", 2: "standard", 3: "standard", 4: "standard"}
    got = vehicles(_with(tmp_path, "  - {set: {sensors.gps.class: sbas}, sysid: 3}\n"
                                   "  - {set: {sensors.gps.class: rtk}, role: alpha}\n"))
    assert {s: v.model.sensors.gps.class_ for s, v in got.items()} == {
        1: "rtk", 2: "standard", 3: "sbas", 4: "standard"}


def test_later_entries_win_and_the_flight_plan_is_the_entrys(tmp_path: Path) -> None:
    got = vehicles(_with(tmp_path, (
        "  - set: {formation.r_star: 9.0}\n"
        "  - {set: {formation.r_star: 8.0}, sysid: 2}\n"
        "  - {set: {flight_plan.cruise_speed_mps: 2.5}, role: alpha}\n")))
    assert {s: v.config.formation.r_star for s, v in got.items()} == {
        1: 9.0, 2: 8.0, 3: 9.0, 4: 9.0}
    plan = got[1].config.flight_plan
    assert plan.cruise_speed_mps == 2.5
    assert plan.waypoints == ((95.0, 0.0, 10.0),)
    assert plan.takeoff_altitude_m == 10.0


def test_a_whole_section_replaces_it(tmp_path: Path) -> None:
    got = vehicles(_with(tmp_path, "  - {set: {formation: {file: ../formation/convoy.yaml}},"
                                   " role: beta}\n"))
    assert got[2].config.formation == load_config(CONFIGS / "formation" / "convoy.yaml")


@pytest.mark.parametrize(("overrides", "needle", "field", "message"), [
    ("  - {set: {formation.r_star: 0}, role: beta}\n", "r_star",
     "overrides.0.set.formation.r_star", "must be > 0 (got 0)"),
    ("  - set: {loop_rate_hz: 50}\n  - set:\n      formation.bogus: 2\n", "bogus",
     "overrides.1.set.formation.bogus", "unknown key 'bogus'; allowed: r_star, gamma, kappa, "
     "dr_in, dr_out, dr_avoid, eps, tangential"),
    ("  - {set: {drive.max_speed_mps: fast}, sysid: 4}\n", "fast",
     "overrides.0.set.drive.max_speed_mps", "must be a number (got 'fast')"),
    ("  - {set: {drive.max_speed_mps.x: 1}, sysid: 4}\n", "max_speed",
     "overrides.0.set.drive.max_speed_mps.x", "drive.max_speed_mps is a number, not a section"),
    ("  - {set: {flight_plan.waypoints.3.0: 1}, role: alpha}\n", "waypoints",
     "overrides.0.set.flight_plan.waypoints.3.0",
     "flight_plan.waypoints has no item 3 (it has 1)"),
    ("  - {set: {sensors.gps.rate_hz: 0}, sysid: 2}\n", "rate_hz",
     "overrides.0.set.sensors.gps.rate_hz", "must be > 0 (got 0)"),
    ("  - {set: {params.speed_tau_s: 0.5, sensors.gps.bogus: 1}, sysid: 2}\n", "bogus",
     "overrides.0.set.sensors.gps.bogus", "unknown key 'bogus'; allowed: class,"),
    ("  - {set: {sensors.gps.class: dgps}, role: beta}\n", "class",
     "overrides.0.set.sensors.gps.class", "must be one of standard, sbas, rtk (got 'dgps')"),
    ("  - {set: {params.rotor_diameter_m: 1.8, params.max_speed_fwd_mps: 1}, role: alpha}\n",
     "max_speed", "overrides.0.set.params.max_speed_fwd_mps", "unknown key 'max_speed_fwd_mps'"),
    ("  - set: {flight_plan.hold_s: 1.0}\n", "hold_s", "overrides.0.set.flight_plan.hold_s",
     "unknown key 'flight_plan'; allowed: vehicle,"),
    ("  - {set: {vehicle.sysid: 7}, sysid: 2}\n", "vehicle.sysid",
     "overrides[0].set.vehicle.sysid", "give a vehicles: entry a sysid: instead"),
    ("  - {set: {formation..r_star: 7}}\n", "formation..", "overrides[0].set.formation..r_star",
     "'formation..r_star' is not a dotted path"),
    ("  - {set: {loop_rate_hz: 40}, role: beta, sysid: 2}\n", "loop_rate",
     "overrides[0].sysid", "give role or sysid (or neither, for every vehicle)"),
    ("  - {set: {loop_rate_hz: 40}, role: convoy}\n", "convoy", "overrides.0.role",
     "no vehicle of the scenario has role 'convoy' (roles: alpha, beta)"),
    ("  - {set: {loop_rate_hz: 40}, sysid: 9}\n", "sysid: 9", "overrides.0.sysid",
     "no vehicle of the scenario has system id 9 (ids: 1, 2, 3, 4)"),
    ("  - {set: {}, sysid: 2}\n", "set: {}", "overrides[0].set", "must have at least 1 item"),
])
def test_errors_name_the_file_the_line_and_the_path(tmp_path: Path, overrides: str, needle: str,
                                                    field: str, message: str) -> None:
    path = _with(tmp_path, overrides)
    where = f"{display_path(path)}:{line(path, needle, after=FLEET.count(chr(10)))}"
    found = problems(path)
    assert any(p.startswith(f"{where}: {field}: {message}") for p in found), found


def test_a_check_across_fields_names_the_override_and_the_field(tmp_path: Path) -> None:
    path = _with(tmp_path, "  - set:\n      drive.dead_band: 0.1\n    sysid: 3\n")
    fleet = display_path(CONFIGS / "fleet" / "ugv-3.yaml")
    assert problems(path) == [
        f"{display_path(path)}:{line(path, 'dead_band')}: overrides.0.set.drive.dead_band"
        f": makes drive.dead_band_exit of {fleet} invalid for vehicle 3: must be >= "
        "dead_band (0.1)"]


def test_every_problem_is_reported_at_once(tmp_path: Path) -> None:
    path = _with(tmp_path, (
        "  - {set: {formation.r_star: -1}, role: beta}\n"
        "  - {set: {sensors.gps.rate_hz: -5}, sysid: 4}\n"
        "  - {set: {loop_rate_hz: 5}, role: convoy}\n"))
    fields = [p.split(": ")[1] for p in problems(path)]
    assert fields == ["overrides.0.set.formation.r_star", "overrides.1.set.sensors.gps.rate_hz",
                      "overrides.2.role"]


def test_a_flight_plan_for_a_truck_is_refused_at_its_entry(tmp_path: Path) -> None:
    path = write(tmp_path, FLEET.replace(
        "start: [-22, 8]}", "start: [-22, 8], flight_plan: {takeoff_altitude_m: 5}}"))
    assert problems(path) == [
        f"{display_path(path)}:{line(path, 'ugv-2')}: vehicles.1.flight_plan: only for a UAV "
        f"({display_path(CONFIGS / 'fleet' / 'ugv-2.yaml')} is not a kind: uav config)"]


def test_the_files_own_errors_keep_their_lines(tmp_path: Path) -> None:
    """A fleet file that is invalid by itself is reported at its own line, overridden or not."""
    fleet = tmp_path / "fleet"
    fleet.mkdir()
    for name in ("uav-1", "ugv-2", "ugv-3", "ugv-4"):
        text = (CONFIGS / "fleet" / f"{name}.yaml").read_text()
        text = text.replace("../formation/", f"{CONFIGS}/formation/")
        text = text.replace("../fuzzy/", f"{CONFIGS}/fuzzy/")
        if name == "ugv-3":
            text = text.replace("  dead_band_exit: 0.06", "  dead_band_exit: 0.01")
        (fleet / f"{name}.yaml").write_text(text)
    expected = (f"{display_path(fleet / 'ugv-3.yaml')}:"
                f"{line(fleet / 'ugv-3.yaml', 'dead_band_exit')}"
                ": drive.dead_band_exit: must be >= dead_band (0.02)")
    scenario = FLEET.replace("FLEET", str(fleet))
    assert problems(write(tmp_path, scenario, "plain.yaml")) == [expected]
    overridden = scenario + "overrides:\n  - {set: {drive.speed_gain: 1.5}, sysid: 3}\n"
    assert problems(write(tmp_path, overridden, "over.yaml")) == [expected]
