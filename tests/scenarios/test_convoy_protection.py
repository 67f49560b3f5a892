"""The convoy-protection mission end to end (paper section 4): `sitl run` on
configs/scenarios/convoy-protection.yaml for its full 300 s, judged by the scenario's own
`expect:` block, with Fig. 6 and Fig. 7 written.

The run is the command a user types, in its own process with ``--workers 2`` (its 43 vehicles
step in two forked processes, the same results as one: tests/world/test_parallel_world.py), so
the suite's longest lockstep run uses both cores; the tests read its report.json."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from sitl.world import load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "configs/scenarios/convoy-protection.yaml"


@pytest.fixture(scope="module")
def convoy_run(tmp_path_factory):
    scenario = load_scenario(SCENARIO)
    out = tmp_path_factory.mktemp("convoy")
    sitl = Path(sys.executable).with_name("sitl")
    done = subprocess.run([str(sitl), "run", str(SCENARIO), "--workers", "2", "--out", str(out)],
                          capture_output=True, text=True, timeout=850)
    assert done.returncode in (0, 1), done.stderr[-3000:]
    rep = json.loads((out / "report.json").read_text())
    return scenario, out, rep


@pytest.mark.scenario
@pytest.mark.timeout(900)
def test_expectations_hold(convoy_run):
    scenario, out, rep = convoy_run
    names = {e.metric for e in scenario.expect}
    assert {"band_occupancy", "min_pair_distance_over_avoid", "convoy_intrusions",
            "ellipse_axis_ratio_drop", "ellipse_axis_ratio_recovery"} <= names
    failed = [e for e in rep["expectations"] if not e["passed"]]
    assert not failed, failed
    assert rep["passed"]
    saved = json.loads((out / "report.json").read_text())
    assert saved["passed"] and saved["sim_seconds"] == pytest.approx(300.0)


@pytest.mark.scenario
@pytest.mark.timeout(900)
def test_forty_uavs_three_trucks_and_the_ellipse(convoy_run):
    _, _, rep = convoy_run
    m = rep["metrics"]
    vehicles = rep["vehicles"]
    uavs = [v for v in vehicles.values() if v["role"] == "beta"]
    trucks = [v for v in vehicles.values() if v["role"] == "convoy"]
    assert len(uavs) == 40 and len(trucks) == 3
    assert all(v["kind"] == "copter" and v["mode"] == "GUIDED" and v["armed"] for v in uavs)
    assert not any(v["crashed"] for v in vehicles.values())
    assert m["followers"] == 40
    assert m["band_occupancy"] >= 0.90
    assert m["convergence_time_s"] is not None
    assert m["min_pair_distance_m"] >= 0.8 * m["dr_avoid_m"]
    assert m["convoy_min_distance_m"] > m["convoy_clearance_m"]
    # Strung out on the straights, near circular in the bend, strung out again after it.
    assert m["ellipse_axis_ratio_start"] >= 1.5
    assert m["ellipse_axis_ratio_min"] <= 1.2
    assert m["ellipse_axis_ratio_end"] >= 1.5


@pytest.mark.scenario
@pytest.mark.timeout(900)
def test_figures_written(convoy_run):
    _, out, _ = convoy_run
    for name in ("fig6_convoy_snapshots.png", "fig7_ellipse.png", "telemetry.tlog"):
        path = out / name
        assert path.is_file() and path.stat().st_size > 10_000, name
    assert (out / "fig6_convoy_snapshots.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
