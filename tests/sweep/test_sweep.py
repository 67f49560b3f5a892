"""``sitl sweep`` end to end on the tiny scenario: campaign.json and the reports, the same per-run
results serially, on a local pool of 2 and on a real Dask cluster (a scheduler and two workers
on loopback, started here), the rerun command reproducing a run, a run that raises, and the
exit statuses."""

from __future__ import annotations

import io
import json
import shlex
import subprocess
import sys
from pathlib import Path

import pytest
from sweep_helpers import REPO, tiny_scenario, write

from sitl.campaign import Campaign, Variant, load_campaign
from sitl.dask_cluster import loopback_cluster
from sitl.sweep import CAMPAIGN_NAME, Progress, main, run_campaign

BIN = Path(sys.executable).parent

CAMPAIGN = """\
kind: campaign
name: tiny-campaign
scenario: tiny.yaml
seeds: [1, 2]
duration_s: 6
vary:
  - name: calm
  - name: breeze
    set: {wind.mean_enu_mps: [1.5, 0, 0], vehicles.1.start: [-14, 5]}
    overrides:
      - {role: beta, set: {drive.max_speed_mps: 2.5}}
expect:
  - {metric: pass_rate, op: ">=", value: 0.0}
  - {metric: min_pair_distance_over_avoid.min, op: ">=", value: 0.0, per: campaign}
"""


@pytest.fixture(scope="module")
def campaign(tmp_path_factory) -> Campaign:
    d = tmp_path_factory.mktemp("campaign")
    tiny_scenario(d / "tiny.yaml")
    return load_campaign(write(d / "campaign.yaml", CAMPAIGN))


@pytest.fixture(scope="module")
def serial(campaign, tmp_path_factory) -> dict:
    out = tmp_path_factory.mktemp("serial")
    return run_campaign(campaign, out, workers=1, stream=io.StringIO())


def per_run(doc: dict) -> list[tuple]:
    """What must not depend on where a run ran (wall times and paths excluded)."""
    return [(r["variant"], r["seed"], r["overrides"], r["passed"], r["failed_expectations"],
             r["metrics"], r["error"]) for r in doc["runs"]]


def test_campaign_json_and_reports(serial):
    doc = serial
    out = Path(doc["runs"][0]["report"]).parents[3]
    assert json.loads((out / CAMPAIGN_NAME).read_text()) == json.loads(json.dumps(doc))
    assert [(r["variant"], r["seed"]) for r in doc["runs"]] == [
        ("calm", 1), ("calm", 2), ("breeze", 1), ("breeze", 2)]
    assert doc["engine"] == "serial"
    for run in doc["runs"]:
        assert run["error"] is None and run["metrics"]["followers"] == 2
        report = json.loads(Path(run["report"]).read_text())
        assert Path(run["report"]) == out / "runs" / run["variant"] / f"seed-{run['seed']}" \
            / "report.json"
        assert report["seed"] == run["seed"] and report["metrics"] == run["metrics"]
        assert report["sim_seconds"] == 6.0
        assert run["passed"] == report["passed"]
        assert run["failed_expectations"] == [e["name"] for e in report["expectations"]
                                              if not e["passed"]]
    assert doc["runs"][2]["overrides"] == {
        "duration_s": 6.0, "wind.mean_enu_mps": [1.5, 0, 0], "vehicles.1.start": [-14, 5],
        "overrides": [{"role": "beta", "set": {"drive.max_speed_mps": 2.5}}]}
    # another start: the variants are different runs
    assert doc["runs"][0]["metrics"] != doc["runs"][2]["metrics"]
    s = doc["summary"]
    assert s["runs"] == 4 and set(s["variants"]) == {"calm", "breeze"}
    assert s["passed"] == sum(r["passed"] for r in doc["runs"])
    assert s["variants"]["calm"]["runs"] == 2
    pair = [r["metrics"]["min_pair_distance_over_avoid"] for r in doc["runs"]]
    assert s["metrics"]["min_pair_distance_over_avoid"]["min"] == min(pair)
    assert [(e["variant"], e["passed"]) for e in doc["expectations"]] == [
        ("calm", True), ("breeze", True), (None, True)]
    assert doc["passed"]
    for name in ("pass_rate.png", "distributions.png"):
        assert (out / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_local_pool_gives_the_serial_results(campaign, serial, tmp_path):
    doc = run_campaign(campaign, tmp_path, workers=2, stream=io.StringIO())
    assert doc["engine"] == "local pool of 2"
    assert per_run(doc) == per_run(serial)
    assert doc["summary"] == serial["summary"]


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """``dask scheduler`` and two ``dask worker``s on 127.0.0.1; yields the address."""
    with loopback_cluster(2, tmp_path_factory.mktemp("dask")) as address:
        yield address


def test_dask_cluster_gives_the_local_results(campaign, serial, dask_cluster, tmp_path):
    from distributed import Client

    doc = run_campaign(campaign, tmp_path, scheduler=dask_cluster, stream=io.StringIO())
    assert doc["engine"] == f"dask {dask_cluster}"
    assert per_run(doc) == per_run(serial)
    assert doc["summary"] == serial["summary"]
    for run in doc["runs"]:  # the client writes the reports
        assert json.loads(Path(run["report"]).read_text())["metrics"] == run["metrics"]
    with Client(dask_cluster) as client:  # both workers took runs
        assert len(client.nthreads()) == 2


def test_rerun_command_reproduces_a_run(serial, tmp_path):
    run = serial["runs"][3]  # breeze seed 2: a duration, a scenario path and an override
    argv = shlex.split(run["command"])
    assert argv[:2] == ["sitl", "run"] and "--set" in argv and argv[argv.index("--seed") + 1] \
        == "2"
    out = Path(argv[argv.index("--out") + 1])
    assert out.parts[-2:] == ("rerun", "breeze-seed-2")
    argv[argv.index("--out") + 1] = str(tmp_path / "rerun")
    done = subprocess.run([str(BIN / "sitl"), *argv[1:]], capture_output=True, text=True,
                          cwd=REPO, timeout=120)
    assert done.returncode == (0 if run["passed"] else 1), done.stderr
    report = json.loads((tmp_path / "rerun" / "report.json").read_text())
    assert report["metrics"] == run["metrics"]
    assert report["passed"] == run["passed"]
    assert (tmp_path / "rerun" / "telemetry.tlog").stat().st_size > 0


def test_a_run_that_raises_is_recorded_and_the_campaign_goes_on(tmp_path):
    scenario = tiny_scenario(tmp_path / "tiny.yaml", duration_s=3.0)
    c = Campaign("broken", scenario, (1,), (
        Variant("broken", {"vehicles.0.model": str(tmp_path / "no-such-model.yaml")}),
        Variant("fine", {})))
    doc = run_campaign(c, tmp_path / "out", workers=1, stream=io.StringIO())
    broken, fine = doc["runs"]
    assert not broken["passed"] and broken["report"] is None and broken["metrics"] is None
    assert "no-such-model.yaml" in broken["error"] and "Traceback" in broken["traceback"]
    assert fine["error"] is None and Path(fine["report"]).is_file()
    assert doc["summary"]["errors"] == 1
    assert not doc["passed"]  # no expectations: every run must pass


def _campaign_file(d: Path, expect: str) -> Path:
    tiny_scenario(d / "tiny.yaml", duration_s=3.0)
    return write(d / "c.yaml", "kind: campaign\nname: exit\nscenario: tiny.yaml\nseeds: [1]\n"
                 f"expect:\n  - {expect}\n")


@pytest.mark.parametrize(("expect", "status"), [
    ("{metric: min_pair_distance_over_avoid.min, op: '>=', value: 0}", 0),
    ("{metric: min_pair_distance_over_avoid.min, op: '>=', value: 1000}", 1),
])
def test_exit_status_follows_the_campaign_expectations(tmp_path, capsys, expect, status):
    path = _campaign_file(tmp_path, expect)
    assert main([str(path), "--workers", "1", "--out", str(tmp_path / "out")]) == status
    text = capsys.readouterr().out
    assert ("PASSED" if status == 0 else "FAILED") in text.splitlines()[-1]
    assert "variant" in text and "baseline" in text
    assert json.loads((tmp_path / "out" / CAMPAIGN_NAME).read_text())["passed"] == (status == 0)


def test_failed_runs_print_their_rerun_command(tmp_path, capsys):
    scenario = tiny_scenario(tmp_path / "tiny.yaml", duration_s=3.0, expect=[
        {"metric": "band_occupancy", "op": ">=", "value": 2.0, "name": "impossible"}])
    assert main([str(scenario), "--seeds", "1", "--workers", "1",
                 "--out", str(tmp_path / "out")]) == 1
    text = capsys.readouterr().out
    assert "baseline seed 1: impossible" in text
    assert f"sitl run {scenario} --seed 1 --out {tmp_path / 'out' / 'rerun'}" in text


@pytest.mark.parametrize("argv", [
    ["{bad}"], ["{scenario}"], ["{campaign}", "--seeds", "3"], ["{scenario}", "--seeds", "0"],
    ["{campaign}", "--workers", "0"],
])
def test_bad_files_and_arguments_exit_2(tmp_path, capsys, argv):
    paths = {"bad": write(tmp_path / "bad.yaml", "kind: campaign\nname: x\n"),
             "campaign": _campaign_file(tmp_path, "{metric: pass_rate, op: '>=', value: 1}"),
             "scenario": tmp_path / "tiny.yaml"}
    args = [a.format(**{k: str(v) for k, v in paths.items()}) for a in argv]
    assert main([*args, "--out", str(tmp_path / "out")]) == 2
    assert not (tmp_path / "out").exists()
    assert capsys.readouterr().err.strip()


def test_progress_line_per_run_off_a_terminal():
    stream = io.StringIO()
    p = Progress(4, 2, stream)
    p("a", 1, True, 10.0)
    p("a", 2, False, 12.0)
    lines = stream.getvalue().splitlines()
    assert len(lines) == 2
    assert "2/4 runs  1 failed" in lines[1] and "~0:11 left" in lines[1]
    assert "a seed 2: FAIL" in lines[1]
