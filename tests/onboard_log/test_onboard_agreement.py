"""A simulated run's onboard logs give its report: ``sitl report`` on the per-companion tlogs
of a lockstep run (``sitl run --onboard-logs``) agrees with the run's ``report.json`` on every
key that does not need the truth, and the logging changes nothing in the run.

Tolerance: relative and absolute 1e-9 (sitl.log_report.REL_TOL). The rebuilt run is the same
numbers as the world's recording: the same telemetry replayed into the same link objects at the
same instants; what differs is round-off (the world's clock adds 0.02 s steps, the logs stamp
whole microseconds and the report samples at k / 10 s; measured worst relative difference
1.7e-15 on the field experiment's first 90 s), nothing a metric could show (1e-9 of a 7 m ring
is 7 nm).
"""

from __future__ import annotations

import json
from pathlib import Path

from sitl import log_report
from sitl.onboard_read import read_logs
from sitl.report import write_report
from sitl.run import judge_lockstep
from sitl.world import load_scenario

REPO = Path(__file__).resolve().parents[2]
SCENARIO = REPO / "configs" / "scenarios" / "field-experiment.yaml"
FOLLOWER = REPO / "configs" / "fleet" / "ugv-2.yaml"


def test_the_onboard_report_of_a_lockstep_run_agrees_with_its_report_json(tmp_path, capsys):
    scenario = load_scenario(SCENARIO)
    rep, _, _ = judge_lockstep(scenario, 62.0, 7, onboard_dir=tmp_path / "onboard")
    write_report(tmp_path, rep)
    logs = sorted((tmp_path / "onboard").glob("*.tlog"))
    assert sorted(read_logs(logs)) == [1, 2, 3, 4]
    out = tmp_path / "from-logs"
    code = log_report.main([*map(str, logs), "--config", str(FOLLOWER), "--no-figures",
                            "--out", str(out), "--compare", str(tmp_path / "report.json")])
    printed = capsys.readouterr().out
    assert code == 0, printed
    onboard = json.loads((out / log_report.REPORT_NAME).read_text())
    rows = log_report.compare(onboard, rep)
    assert len(rows) >= 40 and all(r["agree"] for r in rows), [r for r in rows if not r["agree"]]
    m = onboard["metrics"]
    # judged on something: the followers converged in their own view and were sampled after
    assert m["converged_estimate"] is True and m["band_samples_estimate"] > 1000
    assert m["band_occupancy_whole_run_estimate"] is not None and m["followers"] == 3
    # no truth is made up: every other key of report.json is named as not from the logs
    left = set(onboard["not_from_onboard_logs"]["keys"])
    assert {"band_occupancy", "min_pair_distance_m", "gps_error_rms_m", "landed",
            "waypoint_miss_m"} <= left
    assert set(rep["metrics"]) <= set(m) | left
    assert not set(m) & left


def test_onboard_logs_change_nothing_in_the_run(tmp_path):
    scenario = load_scenario(SCENARIO)
    frames: dict[str, list[tuple[float, bytes]]] = {"with": [], "without": []}
    reports = {}
    for name, onboard_dir in (("with", tmp_path / "onboard"), ("without", None)):
        reports[name], _, _ = judge_lockstep(
            scenario, 15.0, 7, tap=lambda t, b, f=frames[name]: f.append((t, bytes(b))),
            onboard_dir=onboard_dir)
        reports[name].pop("wall_seconds")
    assert reports["with"] == reports["without"]
    assert frames["with"] == frames["without"] and len(frames["with"]) > 5_000
    assert len(list((tmp_path / "onboard").glob("*.tlog"))) == 4
