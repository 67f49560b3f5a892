"""A real-time run judged like the lockstep run of the same scenario and seed.

The field experiment (configs/scenarios/field-experiment.yaml, seed 7) runs twice for
:data:`DURATION_S`: in lockstep (``sitl.run.judge_lockstep``) and with real processes over UDP
(``sitl.realtime.run.judge_realtime``: ``sitl radio``, a ``sitl vehicle`` per vehicle, a
companion daemon per vehicle). The span covers the convergence, the take-off and the route's
first corner, where the outer truck rides widest. Checked:

* the band occupancy (swarm, own-GPS view and each truck) of the real-time run is within 0.03 of
  the lockstep run's (the tolerance of ``sitl run --realtime``'s parity, docs/scenarios.md);
* the helicopter flies the scenario's route (its ``flight_plan:``; the daemon config's own is a
  30 m square), to within the plan's 2 m acceptance radius of its first waypoint;
* the report has what the lockstep report has: hover metrics, every directed radio link between
  the four vehicles, a GPS error; the tlog holds both directions of every vehicle link and the
  field bus; the ground station line names every vehicle's UDP port;
* each daemon wrote its onboard log, and ``sitl report`` on those four logs judges the band
  (the followers' own estimates) within the same 0.03 of the run's report.

A second test runs the convoy with ten UAV betas (``swarms.0.count: 10``; the ten in one ``sitl
vehicle`` process) for 8 s and checks it ends with a report of all thirteen vehicles.
"""

from __future__ import annotations

import json
import pickle
from pathlib import Path

import pytest

from sitl.log_report import build as onboard_report
from sitl.realtime.run import judge_realtime
from sitl.run import judge_lockstep
from sitl.tlog import iter_records
from sitl.world import load_scenario

REPO = Path(__file__).resolve().parents[2]
FIELD = REPO / "configs" / "scenarios" / "field-experiment.yaml"
CONVOY = REPO / "configs" / "scenarios" / "convoy-protection.yaml"
#: simulated seconds of each run: convergence (~4 s), take-off (~15 s) and the first corner of
#: the route (~80-110 s)
DURATION_S = 110.0
#: the largest difference in band occupancy between the two runs
TOLERANCE = 0.03
GCS_SYSID = 255


def _header(frame: bytes) -> tuple[int, int, int]:
    """(source system, source component, message id) of a MAVLink 1 or 2 frame."""
    if frame[0] == 0xFD:
        return frame[5], frame[6], frame[7] | frame[8] << 8 | frame[9] << 16
    return frame[3], frame[4], frame[5]


@pytest.fixture(scope="module")
def runs(tmp_path_factory):
    scenario = load_scenario(FIELD)
    lockstep, _, _ = judge_lockstep(scenario, DURATION_S, scenario.seed)
    out = tmp_path_factory.mktemp("realtime")
    lines: list[str] = []
    realtime, trace, _ = judge_realtime(scenario, FIELD, out, DURATION_S, scenario.seed,
                                        announce=lines.append, safe_stop=False)
    with (out / "realtime-trace.pickle").open("wb") as f:  # to study a failed run afterwards
        pickle.dump(trace, f)
    for name, rep in (("lockstep", lockstep), ("realtime", realtime)):
        (out / f"{name}.json").write_text(json.dumps(rep, indent=1, default=str),
                                          encoding="utf-8")
        print(name, json.dumps({k: rep["metrics"].get(k) for k in
                                ("band_occupancy", "band_occupancy_estimate",
                                 "rms_radial_error_m")}),
              {s: rep["vehicles"][s]["band_occupancy"] for s in ("2", "3", "4")})
    return lockstep, realtime, out, lines


@pytest.mark.e2e
@pytest.mark.timeout(300)
def test_band_occupancy_within_003_of_lockstep(runs):
    lockstep, realtime, _, _ = runs
    assert realtime["errors"] == []
    for key in ("band_occupancy", "band_occupancy_estimate"):
        assert realtime["metrics"][key] == pytest.approx(lockstep["metrics"][key],
                                                         abs=TOLERANCE), key
    for sysid in ("2", "3", "4"):
        assert realtime["vehicles"][sysid]["band_occupancy"] == pytest.approx(
            lockstep["vehicles"][sysid]["band_occupancy"], abs=TOLERANCE), sysid


@pytest.mark.e2e
@pytest.mark.timeout(300)
def test_the_helicopter_flies_the_scenarios_route(runs):
    lockstep, realtime, _, _ = runs
    first = realtime["vehicles"]["1"]["waypoint_min_distance_m"][0]
    assert lockstep["vehicles"]["1"]["waypoint_min_distance_m"][0] <= 2.0
    assert first <= 2.0, realtime["vehicles"]["1"]["waypoint_min_distance_m"]


@pytest.mark.e2e
@pytest.mark.timeout(300)
def test_report_and_tlog_hold_what_lockstep_writes(runs):
    lockstep, realtime, out, lines = runs
    metrics = realtime["metrics"]
    for key in ("hover_rms_horizontal_m", "hover_rms_vertical_m", "radio_delivery_ratio",
                "radio_longest_gap_s"):
        assert metrics[key] is not None and lockstep["metrics"][key] is not None, key
    assert sorted((x["src"], x["dst"]) for x in metrics["radio_links"]) == \
        sorted((x["src"], x["dst"]) for x in lockstep["metrics"]["radio_links"])
    assert metrics["gps_error_rms_m"] > 0.0
    ports = realtime["ground_station_ports"]
    assert sorted(int(s) for s in ports) == [1, 2, 3, 4] and lines and all(str(p) in lines[0]
                                                          for p in ports.values())
    seen: set[tuple[int, int]] = set()
    for _, frame in iter_records(out / "telemetry.tlog"):
        src, comp, _ = _header(frame)
        seen.add((src, comp))
    for sysid in (1, 2, 3, 4):
        assert (sysid, 1) in seen, sysid  # its autopilot, on its vehicle link
    assert (GCS_SYSID, 191) in seen  # the companions to their autopilots
    bus = {c for s, c in seen if s in (1, 2, 3, 4) and c != 1}
    assert bus, seen  # the companions on the field bus


@pytest.mark.e2e
@pytest.mark.timeout(300)
def test_the_daemons_onboard_logs_judge_the_band_as_the_report(runs):
    _, realtime, out, _ = runs
    onboard, _ = onboard_report(sorted((out / "realtime" / "onboard").glob("*.tlog")))
    assert sorted(int(log["sysid"]) for log in onboard["logs"]) == [1, 2, 3, 4]
    key = "band_occupancy_estimate"
    assert onboard["metrics"][key] == pytest.approx(realtime["metrics"][key], abs=TOLERANCE)


@pytest.mark.e2e
@pytest.mark.timeout(120)
def test_a_convoy_with_ten_uavs_runs_in_real_time(tmp_path):
    """The path of ``sitl run --realtime`` up to the report (without the UAVs' half-minute
    landing): ``swarms:`` members as vehicles of one ``sitl vehicle`` process each ten."""
    scenario = load_scenario(CONVOY, {"swarms.0.count": 10})
    report, trace, _ = judge_realtime(scenario, CONVOY, tmp_path, 8.0, scenario.seed,
                                      announce=lambda line: None, safe_stop=False)
    assert report["mode"] == "realtime" and report["errors"] == []
    assert sorted(int(s) for s in report["vehicles"]) == [*range(1, 11), 101, 102, 103]
    assert all(len(v.times) >= 30 for v in trace.vehicles.values())
    hosted = (tmp_path / "realtime" / "swarm-0-0.out").read_text(encoding="utf-8")
    assert hosted.count("copter sysid") == 10
    assert report["metrics"]["convoy_min_distance_m"] is not None
