"""Lockstep runs of the fault scenarios, reduced to plain (picklable) arrays.

:func:`run_scenario` ticks a :class:`sitl.world.World` to the end of a scenario and records, on
top of the world's own trace, what each UGV's core decided at every recording tick (its state,
its commanded speed and the GPS gate's counter), so that the tests can tell a stop caused by a
failsafe from one the formation asked for. :func:`run_many` runs several scenarios in worker
processes (the machine's cores in parallel; each run is deterministic for its seed).
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterable
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sitl import metrics
from sitl.trace import Trace
from sitl.world import World, load_scenario

REPO = Path(__file__).resolve().parents[2]
FAULTS_DIR = REPO / "configs" / "scenarios" / "faults"


@dataclass
class RunResult:
    """One finished run: the trace, the metrics, the fault log and the UGV cores' decisions."""

    name: str
    trace: Trace
    metrics: dict[str, Any]
    fault_log: list[tuple[float, str, int, str]]
    dr_avoid: float
    times: np.ndarray
    #: sysid -> (T,) core state names (``FORMATION``, ``HOLD_LEADER_LOST``, ...)
    states: dict[int, np.ndarray] = field(default_factory=dict)
    #: sysid -> (T,) commanded speed, m/s
    speed_cmd: dict[int, np.ndarray] = field(default_factory=dict)
    #: sysid -> (T,) the GPS gate's rejection counter
    gps_rejected: dict[int, np.ndarray] = field(default_factory=dict)
    #: sysid -> (T, 2) the position the core steered by (NaN while it held without one)
    used_xy: dict[int, np.ndarray] = field(default_factory=dict)
    counters: dict[int, dict[str, int]] = field(default_factory=dict)
    wall_s: float = 0.0


def run_scenario(path: str | Path, duration: float | None = None) -> RunResult:
    """Run the scenario at ``path`` (to its ``duration_s``, or ``duration``) in lockstep."""
    import time

    started = time.perf_counter()
    scenario = load_scenario(path)
    world = World(scenario)
    end = float(scenario.duration_s if duration is None else duration)
    ugvs = [u for u in world.units.values() if u.kind == "rover"]
    times: list[float] = []
    states: dict[int, list[str]] = {u.sysid: [] for u in ugvs}
    speeds: dict[int, list[float]] = {u.sysid: [] for u in ugvs}
    rejected: dict[int, list[int]] = {u.sysid: [] for u in ugvs}
    used: dict[int, list[tuple[float, float]]] = {u.sysid: [] for u in ugvs}
    period = 1.0 / scenario.record_hz
    next_sample = 0.0
    for _ in range(int(round(end / world.dt))):
        t = world.tick()
        if t + 1e-9 < next_sample:
            continue
        next_sample += period
        times.append(t)
        for u in ugvs:
            out = u.node.last_output
            states[u.sysid].append("" if out is None else str(out.state))
            speeds[u.sysid].append(0.0 if out is None else float(out.command.speed_mps))
            rejected[u.sysid].append(0 if out is None else int(out.counters.gps_rejected))
            pos = None if out is None else out.position
            used[u.sysid].append((math.nan, math.nan) if pos is None else
                                 (float(pos[0]), float(pos[1])))
    trace = world.trace()
    params = world.formation_params()
    return RunResult(
        name=scenario.name,
        trace=trace,
        metrics=metrics.compute(trace, params),
        fault_log=list(world.faults.log),
        dr_avoid=float(params.dr_avoid),
        times=np.asarray(times),
        states={k: np.asarray(v) for k, v in states.items()},
        speed_cmd={k: np.asarray(v) for k, v in speeds.items()},
        gps_rejected={k: np.asarray(v) for k, v in rejected.items()},
        used_xy={k: np.asarray(v, dtype=float).reshape(-1, 2) for k, v in used.items()},
        counters={s: u.node.counters() for s, u in world.units.items()},
        wall_s=time.perf_counter() - started,
    )


def run_many(paths: Iterable[str | Path]) -> dict[str, RunResult]:
    """Run each scenario in a worker process; results keyed by the file's stem."""
    paths = [Path(p) for p in paths]
    workers = max(1, min(len(paths), os.cpu_count() or 1))
    with ProcessPoolExecutor(max_workers=workers) as pool:
        futures = {p.stem: pool.submit(run_scenario, p) for p in paths}
        return {name: f.result(timeout=900) for name, f in futures.items()}


def speed(trace: Trace, sysid: int) -> np.ndarray:
    """Horizontal true speed of ``sysid`` at each recorded sample, m/s."""
    v = trace.vehicles[sysid].velocity
    return np.hypot(v[:, 0], v[:, 1])


def ugv_ids(trace: Trace) -> list[int]:
    return sorted(s for s, v in trace.vehicles.items() if v.kind == "rover")


def pair_distances(trace: Trace, ids: list[int]) -> np.ndarray:
    """(T,) smallest horizontal distance between any two of ``ids`` at each sample."""
    xy = np.stack([trace.vehicles[s].position[:, :2] for s in ids])
    best = np.full(xy.shape[1], np.inf)
    for i in range(len(ids)):
        for j in range(i + 1, len(ids)):
            best = np.minimum(best, np.hypot(*(xy[i] - xy[j]).T))
    return best


def in_band(trace: Trace, sysid: int, dr_in: float, dr_out: float) -> np.ndarray:
    """(T,) whether ``sysid`` is inside the band of the broadcast formation at each sample (eq 5
    radius within ``[R* - dr_in, R* + dr_out]``; false where no formation is known yet)."""
    v = trace.vehicles[sysid]
    fs = metrics.formation_at(trace.formation, v.times)
    r = metrics.weighted_radius(v.position[:, :2], fs.center, fs.heading, fs.gamma)
    err = r - fs.r_star
    with np.errstate(invalid="ignore"):
        return fs.valid & (err >= -dr_in) & (err <= dr_out)
