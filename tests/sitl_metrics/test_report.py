"""sitl.report: fixed keys, expectations (pass, fail, missing metric), JSON file, terminal table."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synth_traces import Params, make_trace

from sitl import metrics, report

FIXED = [
    "scenario",
    "mode",
    "seed",
    "sim_seconds",
    "wall_seconds",
    "metrics",
    "vehicles",
    "expectations",
    "passed",
]


def run_report(expect, **kw):
    m = metrics.compute(make_trace(n=3), Params())
    info = {1: {"kind": "heli", "role": "alpha", "crashed": False}}
    return report.build_report(
        "field-experiment", "lockstep", 7, 300.0, 12.5, m, info, expect, **kw
    )


def test_fixed_keys_and_vehicles_by_sysid():
    r = run_report([])
    assert list(r)[: len(FIXED)] == FIXED
    assert r["passed"] is True and r["expectations"] == []
    for key in (
        "band_occupancy",
        "convergence_time_s",
        "rms_radial_error_m",
        "min_pair_distance_m",
        "p5_pair_distance_m",
    ):
        assert key in r["metrics"]
    assert "vehicles" not in r["metrics"]
    assert list(r["vehicles"]) == ["1", "10", "11", "12"]
    assert r["vehicles"]["1"]["crashed"] is False  # the world's info merged in
    assert r["vehicles"]["10"]["band_occupancy"] == 1.0


def test_expectations_pass_and_fail():
    r = run_report(
        [
            {"metric": "band_occupancy", "op": ">=", "value": 0.95},
            {"metric": "convergence_time_s", "op": "<=", "value": 60},
            {"metric": "rms_radial_error_m", "op": ">", "value": 1.0, "name": "wobbly"},
            {"metric": "converged", "op": "==", "value": True},
            {"metric": "waypoint_miss_m", "op": "<", "value": 2.0},
        ]
    )
    rows = r["expectations"]
    assert [e["passed"] for e in rows] == [True, True, False, True, False]
    assert rows[2] == {
        "name": "wobbly",
        "op": ">",
        "value": 1.0,
        "actual": 0.0,
        "passed": False,
        "metric": "rms_radial_error_m",
    }
    assert set(rows[0]) == {"name", "op", "value", "actual", "passed"}
    assert r["passed"] is False


def test_a_yes_no_expectation_from_yaml_compares_as_a_boolean():
    """``value: true`` stays a boolean (a float 1.0 would fail every yes/no metric)."""
    from sitl.scenario import Expectation

    yes = Expectation.model_validate({"metric": "landed", "op": "==", "value": True})
    assert yes.value is True
    assert report.check(yes, True) and not report.check(yes, False)
    assert not report.check(yes, 1.0)
    assert Expectation.model_validate({"metric": "x", "op": ">=", "value": 1}).value == 1.0


def test_missing_metric_fails_with_null_actual_and_never_crashes():
    r = run_report(
        [
            {"metric": "convoy_min_distance_m", "op": ">=", "value": 10},
            {"metric": "no_such_metric", "op": "==", "value": 0},
            {"metric": "radio_links.7.delivery_ratio", "op": ">=", "value": 0.5},
        ]
    )
    assert [(e["actual"], e["passed"]) for e in r["expectations"]] == [(None, False)] * 3
    assert r["passed"] is False


def test_dotted_paths_reach_nested_and_per_vehicle_values():
    r = run_report(
        [
            {"metric": "radio_links.0.delivery_ratio", "op": ">=", "value": 0.9},
            {"metric": "vehicles.11.band_occupancy", "op": "==", "value": 1},
            {"metric": "waypoint_min_distance_m.1", "op": "<=", "value": 5.0},
        ]
    )
    assert [e["actual"] for e in r["expectations"]] == [0.95, 1.0, 5.0]
    assert r["passed"] is True


def test_null_metric_values_fail():
    m = metrics.compute(make_trace(n=1), Params())  # one follower: no pairs
    r = report.build_report(
        "x",
        "lockstep",
        0,
        1,
        1,
        m,
        None,
        [{"metric": "min_pair_distance_m", "op": ">=", "value": 0}],
    )
    assert r["expectations"][0]["actual"] is None and r["passed"] is False


@pytest.mark.parametrize(
    "bad",
    [
        {"band_occupancy": ">= 0.9"},
        [{"metric": "band_occupancy", "op": "=>", "value": 0.9}],
        [{"metric": "band_occupancy", "op": ">=", "value": "0.9"}],
        [{"metric": "band_occupancy", "op": ">=", "value": float("nan")}],
        [{"metric": "band_occupancy", "op": ">=", "value": True}],
        [{"op": ">=", "value": 0.9}],
        [{"metric": "band_occupancy", "op": ">=", "value": 0.9, "tolerance": 1}],
        ["band_occupancy >= 0.9"],
    ],
)
def test_malformed_expect_blocks_are_rejected(bad):
    with pytest.raises(report.ExpectationError):
        report.parse_expectations(bad)


def test_write_report_is_strict_json(tmp_path):
    r = run_report([{"metric": "band_occupancy", "op": ">=", "value": 0.9}])
    r["metrics"]["weird"] = float("nan")
    r["metrics"]["array"] = np.array([1.0, np.inf])
    path = report.write_report(tmp_path / "out", r)
    assert path.name == "report.json"
    text = path.read_text()
    assert "NaN" not in text and "Infinity" not in text
    back = json.loads(text)
    assert back["metrics"]["weird"] is None and back["metrics"]["array"] == [1.0, None]
    assert report.load_report(tmp_path / "out") == back


def test_summary_table_lists_metrics_vehicles_and_expectations():
    r = run_report(
        [
            {"metric": "band_occupancy", "op": ">=", "value": 0.95},
            {"metric": "no_such_metric", "op": "<=", "value": 1},
        ]
    )
    text = report.summary_table(r)
    assert "field-experiment" in text and "lockstep" in text and "24.0x" in text
    assert "band occupancy" in text and "1.000" in text
    lines = text.splitlines()
    assert any(ln.startswith("no_such_metric") and ln.endswith("FAIL") for ln in lines)
    assert any(ln.startswith("band_occupancy") and ln.endswith("PASS") for ln in lines)
    assert any(ln.startswith("12 ") and "rover" in ln for ln in lines)
    assert lines[-1] == "FAILED"
