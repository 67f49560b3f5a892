"""``sitl run SCENARIO.yaml``: rehearse a mission in simulation and judge it.

Lockstep by default (deterministic for a seed, many times faster than real time); ``--realtime``
runs the vehicles, the radio and every companion daemon as separate processes over UDP
(:mod:`sitl.realtime`). Writes to ``--out`` (default ``out/<scenario name>``):

* ``report.json``: scenario, mode, seed, times, metrics, per-vehicle results, expectations;
* ``telemetry.tlog``: every MAVLink frame on the field bus and the vehicle links;
* with ``--onboard-logs``, ``onboard/``: each companion's own tlog, as its daemon writes it
  (:mod:`sitl.onboard_sim`; ``sitl report`` reads them);
* the figures (``sitl.plots``).

Exit status: 0 when every expectation held, 1 when one failed, 2 for a bad scenario file.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any, TextIO

from companion.config import ConfigError


class Progress:
    """One line on the terminal: simulated time, share done and speed."""

    def __init__(self, duration: float, stream: TextIO) -> None:
        self.duration = duration
        self.stream = stream
        self.start = time.monotonic()
        self.tty = stream.isatty()
        self._last_pct = -10

    def __call__(self, t: float) -> None:
        wall = max(time.monotonic() - self.start, 1e-9)
        pct = int(100 * t / self.duration)
        bar = "#" * (pct // 4) + "." * (25 - pct // 4)
        line = f"[{bar}] {t:7.1f}/{self.duration:.0f} s sim  {t / wall:6.1f}x real time"
        if self.tty:
            self.stream.write("\r" + line)
            self.stream.flush()
        elif pct >= self._last_pct + 10:
            self._last_pct = pct
            self.stream.write(line + "\n")

    def done(self) -> None:
        if self.tty:
            self.stream.write("\n")


def run_lockstep(scenario: Any, out: Path, duration: float, seed: int,
                 progress: Any = None, workers: int = 1,
                 onboard_logs: bool = False) -> dict[str, Any]:
    """Run ``scenario`` in lockstep and write report, tlog and figures to ``out``; with
    ``workers`` > 1 the units step in that many processes (:mod:`sitl.parallel`, the same
    results), with 0 as many as :func:`sitl.parallel.default_workers` picks. ``onboard_logs``:
    each companion's onboard tlog in ``out/onboard/`` (in one process only)."""
    from sitl import plots, report
    from sitl.tlog import TlogWriter
    from sitl.world import SIM_EPOCH_S

    out.mkdir(parents=True, exist_ok=True)
    with TlogWriter(out / "telemetry.tlog", epoch_s=SIM_EPOCH_S) as tlog:
        rep, trace, params = judge_lockstep(scenario, duration, seed, progress, workers,
                                            tlog.write,
                                            out / "onboard" if onboard_logs else None)
    report.write_report(out, rep)
    plots.save_all(trace, params, out)
    return rep


def judge_lockstep(scenario: Any, duration: float, seed: int, progress: Any = None,
                   workers: int = 1, tap: Any = None,
                   onboard_dir: Path | None = None) -> tuple[dict[str, Any], Any, Any]:
    """Run ``scenario`` in lockstep for ``duration`` simulated seconds and judge it, writing
    nothing: ``(report, trace, formation params)``. ``tap`` receives every MAVLink frame (a
    tlog's ``write``); ``workers`` as for :func:`run_lockstep`. The report's ``wall_seconds``
    counts from building the world to the end of the run. ``onboard_dir``: where each
    companion writes its onboard tlog (:mod:`sitl.onboard_sim`; ``ValueError`` with more than
    one worker, whose forked companions would write them in other processes)."""
    from sitl import metrics, report
    from sitl.onboard_sim import world_logs
    from sitl.parallel import ParallelWorld
    from sitl.world import World

    started = time.monotonic()
    world = World(scenario, seed=seed, tap=tap)
    if workers == 0:
        from sitl.parallel import default_workers

        workers = default_workers(world)
    if workers > 1:
        if onboard_dir is not None:
            raise ValueError("onboard logs are written in one process only: use --workers 1")
        with ParallelWorld(world, workers) as runner:
            runner.run(duration, progress)
            trace, summary = runner.trace(), runner.vehicle_summary()
    else:
        with world_logs(world, onboard_dir):
            world.run(duration, progress)
        trace, summary = world.trace(), world.vehicle_summary()
    wall = time.monotonic() - started
    params = world.formation_params()
    values = metrics.compute(trace, params)
    rep = report.build_report(
        scenario.name, "lockstep", world.seed, duration, wall, values,
        summary, [e.model_dump() for e in scenario.expect],
        extra={"radio": world.radio.totals(), "faults": world.faults.log},
    )
    return rep, trace, params


def parse_set(items: list[str]) -> dict[str, Any]:
    """``--set KEY=VALUE`` options as a scenario patch (:func:`sitl.world.load_scenario`):
    VALUE is YAML read as in config files; ``overrides`` given as one entry or a list, and
    more than once, is one list in order. ``ValueError`` for an item that is not KEY=VALUE."""
    from companion.config.loader import parse_value

    patch: dict[str, Any] = {}
    for item in items:
        key, sep, text = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--set: expected KEY=VALUE, got {item!r}")
        try:
            value = parse_value(text)
        except ValueError as exc:
            raise ValueError(f"--set {key}: the value is not YAML ({exc})") from None
        if key == "overrides":
            value = patch.get(key, []) + (value if isinstance(value, list) else [value])
        patch[key] = value
    return patch


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="sitl run", description=__doc__.splitlines()[0])
    parser.add_argument("scenario", help="scenario YAML (configs/scenarios/*.yaml)")
    parser.add_argument("--out", help="output directory (default out/<scenario name>)")
    parser.add_argument("--duration", type=float, help="simulated seconds (default: scenario's)")
    parser.add_argument("--seed", type=int, help="random seed (default: scenario's)")
    parser.add_argument("--realtime", action="store_true",
                        help="real processes over UDP on loopback instead of lockstep")
    parser.add_argument("--workers", default="1",
                        help="lockstep worker processes: a number, or 'auto' (one per 8 "
                             "vehicles, at most one per core); the same results as 1 "
                             "(default 1)")
    parser.add_argument("--onboard-logs", action="store_true",
                        help="lockstep, one process: also write each companion's onboard tlog "
                             "to OUT/onboard/ as its daemon would (sitl report reads them; "
                             "docs/onboard-logs.md)")
    parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE",
                        help="set a field of the scenario by dotted path (duration_s=60, "
                             "vehicles.1.start=[3,4]), VALUE in YAML; 'overrides=' adds "
                             "override entries ({set: {formation.r_star: 8}, role: beta}) to "
                             "the scenario's own (docs/scenarios.md); repeatable")
    args = parser.parse_args(argv)
    from sitl.world import load_scenario

    try:
        scenario = load_scenario(args.scenario, parse_set(args.set))
        if args.realtime:
            from sitl.realtime import scenario_members

            scenario_members(scenario)
    except (ConfigError, ValueError) as exc:
        print(exc, file=sys.stderr)
        return 2
    try:
        workers = 0 if args.workers == "auto" else int(args.workers)
        if workers < 1 and args.workers != "auto":
            raise ValueError
    except ValueError:
        print(f"--workers: expected a number >= 1 or 'auto', got {args.workers!r}",
              file=sys.stderr)
        return 2
    duration = float(args.duration or scenario.duration_s)
    seed = int(scenario.seed if args.seed is None else args.seed)
    out = Path(args.out or Path("out") / scenario.name)
    progress = Progress(duration, sys.stderr)
    if args.realtime:
        from sitl.realtime import run_realtime

        rep = run_realtime(scenario, Path(args.scenario), out, duration, seed, progress)
    else:
        if args.onboard_logs and workers != 1:
            print("--onboard-logs: the onboard logs are written with --workers 1 only",
                  file=sys.stderr)
            return 2
        rep = run_lockstep(scenario, out, duration, seed, progress, workers, args.onboard_logs)
    progress.done()
    from sitl.report import summary_table

    print(summary_table(rep))
    print(f"report:  {out / 'report.json'}")
    print(f"figures: {out}/*.png   telemetry: {out / 'telemetry.tlog'}")
    if args.onboard_logs:
        print(f"onboard: {out / 'onboard'}/*.tlog   (sitl report {out / 'onboard'}/*.tlog)")
    return 0 if rep["passed"] else 1
