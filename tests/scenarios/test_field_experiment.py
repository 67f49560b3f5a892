"""What ``make run`` does: ``sitl run configs/scenarios/field-experiment.yaml`` end to end.

One 300 s lockstep run (module fixture) is judged by the scenario's own ``expect:`` block, its
report is checked for the fixed keys, its tlog is read by pymavlink's mavlogdump and the key
numbers are recomputed from the tlog alone (``sitl.tlog.trace_from_tlog``), and the figures are
looked at for more than existence.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from matplotlib.image import imread

from sitl import metrics
from sitl.run import main as sitl_run
from sitl.tlog import mavlogdump, trace_from_tlog
from sitl.world import load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIO = ROOT / "configs" / "scenarios" / "field-experiment.yaml"
REPORT_KEYS = ["scenario", "mode", "seed", "sim_seconds", "wall_seconds", "metrics", "vehicles",
               "expectations", "passed"]
@pytest.fixture(scope="module")
def run(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("field-experiment")
    sitl_run([str(SCENARIO), "--out", str(out)])
    return out


@pytest.fixture(scope="module")
def report(run: Path) -> dict:
    return json.loads((run / "report.json").read_text())


@pytest.mark.scenario
def test_report_has_the_fixed_keys(report: dict) -> None:
    assert list(report)[: len(REPORT_KEYS)] == REPORT_KEYS
    assert report["scenario"] == "field-experiment" and report["mode"] == "lockstep"
    assert report["sim_seconds"] == 300.0
    for key in ("band_occupancy", "convergence_time_s", "rms_radial_error_m",
                "min_pair_distance_m", "p5_pair_distance_m"):
        assert key in report["metrics"], key
    assert set(report["vehicles"]) == {"1", "2", "3", "4"}
    assert not any(v["crashed"] for v in report["vehicles"].values())


@pytest.mark.scenario
def test_expectations_hold(report: dict) -> None:
    """The scenario's own expect block (occupancy >= 0.95, convergence <= 60 s, pairs >= 0.9
    dR_avoid, the UAV within 2 m of each waypoint). For this seed; other seeds (1, 2) converge
    only after a later turn (a truck grazing R* - dR_in for more than the 2 s a dip may last)."""
    results = {e["name"]: e for e in report["expectations"]}
    assert len(results) == 5
    assert any(e.get("metric") == "landed" for e in results.values())
    for e in results.values():
        assert e["passed"], e


@pytest.mark.scenario
def test_the_uav_flew_and_landed(report: dict) -> None:
    uav = report["vehicles"]["1"]
    assert uav["kind"] == "heli" and not uav["armed"]
    assert report["metrics"]["waypoint_miss_m"] <= 2.0


@pytest.mark.scenario
def test_mavlogdump_reads_the_tlog(run: Path) -> None:
    text = mavlogdump(run / "telemetry.tlog", "--types", "GLOBAL_POSITION_INT")
    lines = [ln for ln in text.splitlines() if "GLOBAL_POSITION_INT" in ln]
    assert len(lines) > 1000


@pytest.mark.scenario
def test_report_numbers_recompute_from_the_tlog(run: Path, report: dict) -> None:
    scenario = load_scenario(SCENARIO)
    from companion.config import load_config

    first = load_config(scenario.vehicles[1].config)
    o = first.field.origin
    params = first.formation.to_params()
    trace = trace_from_tlog(run / "telemetry.tlog", (o.lat, o.lon, o.alt), params=params,
                            roles={1: "alpha", 2: "beta", 3: "beta", 4: "beta"},
                            kinds={1: "heli", 2: "rover", 3: "rover", 4: "rover"},
                            formation_sysid=1, component=191)
    again = metrics.compute(trace, params)
    m = report["metrics"]
    # The tlog holds what the vehicles broadcast (their GPS estimates), so it reproduces the
    # followers' own view (the *_estimate keys), not the truth-based band figures.
    assert again["band_occupancy"] == pytest.approx(m["band_occupancy_estimate"], abs=0.03)
    assert again["rms_radial_error_m"] == pytest.approx(m["rms_radial_error_m_estimate"], abs=0.3)
    # The tlog carries the broadcast (GPS) positions; the report's pair distances are true ones.
    assert again["min_pair_distance_m"] == pytest.approx(m["min_pair_distance_m"], abs=2.0)


@pytest.mark.scenario
def test_figures_show_the_run(run: Path) -> None:
    for name in ("fig11_paths.png", "fig12_distance.png", "uav_flight.png"):
        image = imread(run / name)
        assert image.shape[0] > 400 and image.shape[1] > 600, name
        assert np.std(image[..., :3]) > 0.05, f"{name} is blank"
