"""Overrides in a running world and on the command line: ``sitl run --set``, clean errors (exit
2, no traceback) for bad overrides and for invalid fleet or model files, and a short lockstep
run in which the overridden values are the ones the companions act on."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pytest
from overrides_helpers import CONFIGS, FLEET, line, write

from companion.config.errors import display_path
from sitl import run
from sitl.world import World, load_scenario


def test_set_values_are_yaml_and_overrides_add_up() -> None:
    assert run.parse_set(["duration_s=60", "vehicles.1.start=[3, 4]", "radio.loss=1e-3",
                          "name=x y", "overrides={set: {formation.r_star: 8}, role: beta}",
                          "overrides=[{set: {loop_rate_hz: 20}}]"]) == {
        "duration_s": 60, "vehicles.1.start": [3, 4], "radio.loss": 0.001, "name": "x y",
        "overrides": [{"set": {"formation.r_star": 8}, "role": "beta"},
                      {"set": {"loop_rate_hz": 20}}]}
    for bad in ("duration_s", "=3", "a=[1"):
        with pytest.raises(ValueError, match="--set"):
            run.parse_set([bad])


def _run(argv: list[str], capsys: pytest.CaptureFixture[str]) -> tuple[int, str]:
    status = run.main(argv)
    captured = capsys.readouterr()
    return status, captured.err + captured.out


def test_a_bad_override_is_a_clean_error(tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    path = write(tmp_path, FLEET + "overrides:\n  - set:\n      drive.dead_band: 0.1\n")
    status, out = _run([str(path), "--out", str(tmp_path / "out"),
                        "--set", "overrides=[{set: {formation.r_star: 0}, sysid: 2}]"], capsys)
    assert status == 2
    assert "Traceback" not in out
    fleet = display_path(CONFIGS / "fleet" / "ugv-2.yaml")
    assert (f"{display_path(path)}:{line(path, 'dead_band')}: overrides.0.set.drive."
            f"dead_band: makes drive.dead_band_exit of {fleet} invalid for vehicle 2: "
            "must be >= dead_band (0.1)") in out
    assert f"{display_path(path)}: patch overrides.0.set.formation.r_star: must be > 0" in out
    assert not (tmp_path / "out").exists()


def test_an_invalid_fleet_file_is_a_clean_error(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    for part in ("fleet", "formation", "fuzzy", "vehicles"):
        shutil.copytree(CONFIGS / part, tmp_path / part)
    ugv = tmp_path / "fleet" / "ugv-3.yaml"
    ugv.write_text(ugv.read_text().replace("  dead_band_exit: 0.06", "  dead_band_exit: 0.01"))
    emaxx = tmp_path / "vehicles" / "emaxx.yaml"
    emaxx.write_text(emaxx.read_text().replace("wheelbase_m: 0.335", "wheelbase_m: -1"))
    path = write(tmp_path, FLEET, configs=tmp_path)
    status, out = _run([str(path), "--out", str(tmp_path / "out")], capsys)
    assert status == 2
    assert "Traceback" not in out
    assert (f"{display_path(ugv)}:{line(ugv, 'dead_band_exit')}: drive.dead_band_exit: must be "
            ">= dead_band (0.02)") in out
    assert (f"{display_path(emaxx)}:{line(emaxx, 'wheelbase_m')}: params.wheelbase_m: "
            "must be > 0 (got -1)") in out


@pytest.mark.scenario
def test_overrides_act_in_the_running_companions(tmp_path: Path) -> None:
    """20 s of the field experiment: the alpha broadcasts the overridden R* (the followers'
    own formation files say 7 m, and they steer by the broadcast), truck 3 is held to its
    overridden 1 m/s while truck 2 with the same drive config goes faster, and truck 4's
    model has the overridden top speed."""
    scenario = load_scenario(CONFIGS / "scenarios" / "field-experiment.yaml", {
        "duration_s": 20, "overrides": [
            {"set": {"formation.r_star": 9.0}, "role": "alpha"},
            {"set": {"drive.max_speed_mps": 1.0}, "sysid": 3},
            {"set": {"params.max_speed_fwd_mps": 7.0}, "sysid": 4}]})
    world = World(scenario)
    world.run(scenario.duration_s)
    trace = world.trace()
    assert world.units[2].cfg.formation.r_star == 7.0
    assert len(trace.formation.times) > 150
    assert set(trace.formation.r_star.tolist()) == {9.0}
    speed = {s: np.linalg.norm(trace.vehicles[s].velocity[:, :2], axis=1).max() for s in (2, 3)}
    assert speed[3] <= 1.1 < 1.5 < speed[2]
    assert world.units[4].sim.model.params.max_speed_fwd_mps == 7.0
    assert world.units[2].sim.model.params.max_speed_fwd_mps == 10.0
