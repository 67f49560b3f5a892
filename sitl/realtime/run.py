"""``sitl run --realtime SCENARIO``: a scenario with real processes over UDP, judged as in
lockstep.

:func:`run_realtime` runs every vehicle of the scenario (``vehicles:`` and ``swarms:``, with
their identities, flight plans and overrides, :func:`sitl.realtime.members.scenario_members`)
as a :class:`sitl.realtime.fleet.RealtimeFleet` made as one world with the scenario's seed and
wind, for ``duration`` wall seconds after the last daemon is ready; then SIGTERM to every daemon
(each makes its safe exit), the vehicles' telemetry read as a second client, the radio and the
vehicles ended. It writes what the lockstep run writes:

* ``report.json``: the same metrics (:func:`sitl.metrics.compute` on the vehicles' recorded
  truth, :mod:`sitl.realtime.traces`) for the same span, per-vehicle results, expectations;
  beside them the daemons' safe exits, the monitor's counters, the faults not injected;
* ``telemetry.tlog``: every frame of every vehicle link (both ways, tapped by the vehicles)
  and of the field bus (as the monitor heard it), merged in time order
  (:mod:`sitl.realtime.tlogs`);
* the figures (:mod:`sitl.plots`).

Faults (``faults:``) are not injected in real time; they are listed in the report as skipped.
A process that does not start ends the run with :class:`RealtimeStartError` (``sitl run``:
the message on stderr, exit status 1). ``announce`` (default: print to stdout) gets a line
naming the UDP port of each vehicle, where a ground station may join, as soon as the fleet is
up.
"""

from __future__ import annotations

import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

from sitl.realtime.fleet import RealtimeFleet
from sitl.realtime.members import RadioSettings, WorldSettings, scenario_members
from sitl.realtime.processes import LOOPBACK

__all__ = ["RealtimeStartError", "ground_station_line", "judge_realtime", "run_realtime"]


def ground_station_line(fleet: RealtimeFleet) -> str:
    """Where a ground station joins: each vehicle's UDP port (``udpout:`` to it)."""
    ports = fleet.ground_station_ports()
    first = next(iter(ports.values()))
    listed = ", ".join(f"{sysid}: {port}" for sysid, port in ports.items())
    return (f"ground station: mavproxy.py --master udpout:{LOOPBACK}:{first}   "
            f"(UDP ports by system id on {LOOPBACK}: {listed})")


class RealtimeStartError(RuntimeError):
    """A process of the run did not start (its output is in the work directory)."""


def _print(line: str) -> None:
    print(line, flush=True)


def run_realtime(scenario: Any, scenario_path: Path, out: Path, duration: float, seed: int,
                 progress: Callable[[float], None] | None = None,
                 announce: Callable[[str], None] | None = None) -> dict[str, Any]:
    """Run ``scenario`` in real time for ``duration`` seconds and write report, tlog and
    figures to ``out`` (module docstring). Returns the report."""
    from sitl import plots, report

    try:
        rep, trace, params = judge_realtime(scenario, scenario_path, out, duration, seed,
                                            progress, announce)
    except RealtimeStartError as exc:
        print(f"sitl run --realtime: {exc}", file=sys.stderr)
        raise SystemExit(1) from None
    report.write_report(out, rep)
    plots.save_all(trace, params, out)
    return rep


def judge_realtime(scenario: Any, scenario_path: Path, out: Path, duration: float, seed: int,
                   progress: Callable[[float], None] | None = None,
                   announce: Callable[[str], None] | None = None, safe_stop: bool = True
                   ) -> tuple[dict[str, Any], Any, Any]:
    """Run ``scenario`` in real time and judge it: ``(report, trace, formation params)``, as
    :func:`sitl.run.judge_lockstep` gives for lockstep. Writes the processes' files to
    ``out/realtime/`` and the merged ``out/telemetry.tlog``, not the report. ``safe_stop``
    false kills the daemons at the end instead of waiting for their safe exits (a helicopter's
    landing takes half a minute): the metrics, which end at ``duration``, are the same."""
    from sitl import metrics, report
    from sitl.realtime.tlogs import merge_tlogs
    from sitl.tlog import TlogWriter

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    members = scenario_members(scenario)
    started = time.monotonic()
    errors: list[str] = []
    bus_tlog = out / "realtime" / "bus.tlog"
    # the monitor's times count from its t0 on the monotonic clock; the tlog wants Unix time
    with TlogWriter(bus_tlog, epoch_s=time.time() - time.monotonic()) as tlog:
        monitor_t0 = [0.0]

        def tap(t: float, data: bytes) -> None:
            tlog.write(monitor_t0[0] + t, data)

        world = WorldSettings.from_scenario(scenario, seed)
        with RealtimeFleet(members, out / "realtime",
                           radio=RadioSettings.from_scenario(scenario.radio), seed=seed,
                           physics_hz=scenario.physics_hz, tap=tap, world=world) as fleet:
            monitor_t0[0] = fleet.monitor.t0
            try:
                fleet.start()
            except RuntimeError as exc:
                raise RealtimeStartError(f"{exc} (the processes' output: {out / 'realtime'})"
                                         ) from None
            (announce or _print)(ground_station_line(fleet))
            try:
                fleet.run(duration, progress)
            except RuntimeError as exc:
                errors.append(str(exc))
            if safe_stop:
                stop_status = fleet.stop_daemons(timeout=180.0)
                probes = {m.sysid: fleet.probe(m).as_dict() for m in fleet.members}
            else:
                stop_status, probes = fleet.kill_daemons(), {}
            fleet.stop_world()
            trace = fleet.trace(scenario.convoy_clearance_m, until=duration)
            params = fleet.formation_params()
            summary = fleet.summary()
            bus = fleet.monitor.counters()
            ports = fleet.ground_station_ports()
            parts = [bus_tlog] + [m.tlog for m in fleet.members if m.tlog is not None]
    for sysid, entry in summary.items():
        entry["after_stop"] = probes.get(sysid)
        entry["daemon_exit"] = stop_status.get(sysid)
    frames = merge_tlogs(parts, out / "telemetry.tlog")
    wall = time.monotonic() - started
    values = metrics.compute(trace, params)
    rep = report.build_report(
        scenario.name, "realtime", seed, duration, wall, values, summary,
        [e.model_dump() for e in scenario.expect],
        extra={"errors": errors, "monitor": bus, "scenario_file": str(scenario_path),
               "tlog_frames": frames, "ground_station_ports": ports,
               "faults_skipped": [f.model_dump() for f in scenario.faults]},
    )
    return rep, trace, params
