"""sitl.parallel: the lockstep world stepped by forked worker processes gives exactly what one
process gives (trace, tlog frames in order, radio counters, vehicle results, fault log).

The comparison runs in a fresh interpreter: forking a process with other threads alive (pytest
plugins, earlier tests' MAVSDK clients) is unsafe, and ParallelWorld refuses it (tested here)."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
import threading
from pathlib import Path

import pytest

from sitl.parallel import (
    SPIN_S,
    VEHICLES_PER_WORKER,
    ParallelWorld,
    _wait,
    default_workers,
    partition,
)
from sitl.world import World, load_scenario

ROOT = Path(__file__).resolve().parents[2]
SCENARIOS = ROOT / "configs" / "scenarios"

COMPARE = textwrap.dedent("""
    import sys
    import numpy as np
    from sitl.parallel import ParallelWorld
    from sitl.world import World, load_scenario

    path, seconds, workers = sys.argv[1], float(sys.argv[2]), int(sys.argv[3])

    def run(parallel):
        frames = []
        world = World(load_scenario(path), tap=lambda t, d: frames.append((t, bytes(d))))
        if parallel:
            with ParallelWorld(world, workers) as runner:
                # In two legs, as the benchmark runs it.
                runner.run(seconds / 2)
                runner.run(seconds / 2)
                trace, summary = runner.trace(), runner.vehicle_summary()
        else:
            world.run(seconds)
            trace, summary = world.trace(), world.vehicle_summary()
        return trace, summary, frames, world.radio.totals(), list(world.faults.log)

    (ta, sa, fa, ra, la), (tb, sb, fb, rb, lb) = run(False), run(True)
    assert ta.vehicles.keys() == tb.vehicles.keys()
    for sysid, a in ta.vehicles.items():
        b = tb.vehicles[sysid]
        assert np.array_equal(a.times, b.times), sysid
        assert np.array_equal(a.position, b.position), sysid
        assert np.array_equal(a.velocity, b.velocity), sysid
        assert a.extra.keys() == b.extra.keys(), sysid
        for key in a.extra:
            assert np.array_equal(a.extra[key], b.extra[key], equal_nan=True), (sysid, key)
    assert np.array_equal(ta.formation.times, tb.formation.times)
    assert np.array_equal(ta.formation.center, tb.formation.center)
    assert np.array_equal(ta.formation.heading, tb.formation.heading)
    assert sa == sb, "vehicle results differ"
    assert len(fa) == len(fb) and fa == fb, f"tlog frames differ ({len(fa)} vs {len(fb)})"
    assert ra == rb, (ra, rb)
    assert la == lb, (la, lb)
    print("identical", len(fa), "frames", ra["sent"], "datagrams", len(la), "fault events")
""")


def _compare(scenario: Path, seconds: float, workers: int) -> str:
    done = subprocess.run([sys.executable, "-c", COMPARE, str(scenario), str(seconds),
                           str(workers)], capture_output=True, text=True, timeout=240, cwd=ROOT)
    assert done.returncode == 0, done.stderr[-3000:]
    return done.stdout


@pytest.mark.scenario
def test_field_experiment_in_two_workers_is_the_single_process_run() -> None:
    out = _compare(SCENARIOS / "field-experiment.yaml", 24.0, 2)
    assert out.startswith("identical")


@pytest.mark.scenario
def test_faults_act_in_the_workers_as_in_one_process() -> None:
    # The leader goes silent at 4.5 s for 5 s: its worker mutes it, the others notice.
    out = _compare(SCENARIOS / "faults" / "leader-silent.yaml", 14.0, 3)
    words = out.split()
    assert words[0] == "identical" and int(words[5]) == 2  # start and end of the silence


def test_partition_balances_cost_and_keeps_vehicle_order() -> None:
    world = World(load_scenario(SCENARIOS / "field-experiment.yaml"))
    kinds = {s: u.kind for s, u in world.units.items()}
    shares = partition(world, 2)
    assert sorted(s for share in shares for s in share) == sorted(world.units)
    heli = [share for share in shares if any(kinds[s] == "heli" for s in share)]
    assert heli == [[s for s in world.units if kinds[s] == "heli"]]  # the heli's worker: alone
    for share in shares:
        assert share == [s for s in world.units if s in share]
    assert len(partition(world, 10)) == len(world.units)
    # Four vehicles: "auto" keeps them in one process (a second pays, but wants a free core).
    assert len(world.units) < VEHICLES_PER_WORKER and default_workers(world) == 1


def test_refuses_to_fork_with_other_threads_alive() -> None:
    world = World(load_scenario(SCENARIOS / "field-experiment.yaml"))
    stop = threading.Event()
    thread = threading.Thread(target=stop.wait)
    thread.start()
    try:
        with pytest.raises(RuntimeError, match="unsafe with other threads"):
            ParallelWorld(world, 2)
    finally:
        stop.set()
        thread.join()


@pytest.mark.parametrize("spin", [True, False])
def test_wait_returns_when_the_message_is_there(spin: bool) -> None:
    """A waiting process spins at most SPIN_S, then blocks; either way it returns as soon as the
    message is there (here sent at once, and sent after the spin is over)."""
    import multiprocessing

    a, b = multiprocessing.Pipe()
    b.send("now")
    _wait(a, spin)
    assert a.recv() == "now"
    late = threading.Timer(3 * SPIN_S, b.send, args=("late",))
    late.start()
    try:
        _wait(a, spin)
        assert a.recv() == "late"
    finally:
        late.join()
        a.close()
        b.close()


@pytest.mark.scenario
def test_sitl_run_with_workers_writes_the_same_report(tmp_path: Path) -> None:
    def run(workers: str) -> subprocess.CompletedProcess:
        return subprocess.run(
            [sys.executable, "-m", "sitl.cli", "run", str(SCENARIOS / "field-experiment.yaml"),
             "--duration", "8", "--workers", workers, "--out", str(tmp_path / workers)],
            capture_output=True, text=True, timeout=180, cwd=ROOT)

    one, two = run("1"), run("2")
    assert one.returncode == two.returncode, two.stderr[-2000:]
    a = json.loads((tmp_path / "1" / "report.json").read_text())
    b = json.loads((tmp_path / "2" / "report.json").read_text())
    assert a["metrics"] == b["metrics"] and a["vehicles"] == b["vehicles"]
    assert (tmp_path / "1" / "telemetry.tlog").read_bytes() == \
        (tmp_path / "2" / "telemetry.tlog").read_bytes()
    for bad in ("0", "many"):
        done = run(bad)
        assert done.returncode == 2 and "--workers" in done.stderr
