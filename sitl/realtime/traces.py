"""A real-time run as a :class:`sitl.trace.Trace`, the form the metrics and figures take.

The lockstep world samples each vehicle's truth and its companion's estimate at every
recording tick (``sitl.world.World.record_unit``). In real time (:func:`fleet_trace`):

* **truth**: each ``sitl vehicle`` recorded it (:mod:`sitl.realtime.recording`): position,
  velocity, heading, crashed, and the outputs the world records (a heli's throttle channel and
  rotor speed, a rover's or copter's channels 1 and 3);
* **estimate**: what each companion broadcast as its own position (GLOBAL_POSITION_INT on the
  field bus, heard by the bus monitor), interpolated to the truth's sample times; NaN where no
  broadcast is within :data:`ESTIMATE_GAP_S` (the companion had no fix, or was not running);
* **formation**: every FORMATION the monitor heard, with its band widths;
* **radio**: the per-link counters ``sitl radio`` wrote at exit (links between vehicles only);
* **hover target**: a helicopter's, from the target its companion logged (the daemon's
  ``hover_target`` events, if any).

Times count from :attr:`RealtimeFleet.ready_at`, when the last daemon was ready (the instant the
lockstep world's companions all start at, its time zero); samples before it are left out.
Without truth records (a fleet not made as a world) the monitor's positions stand for the truth,
as they did before the vehicles recorded it.
"""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np

from sitl.realtime.bus_monitor import PositionLog
from sitl.realtime.recording import read_truth
from sitl.trace import FormationTrace, RadioLinkStats, Trace, VehicleTrace

__all__ = ["ESTIMATE_GAP_S", "fleet_trace", "radio_links"]

#: the longest gap (s) between two broadcast positions the estimate is interpolated across (a
#: radio burst to the monitor, about 12 lost datagrams at 10 Hz on average, stays inside it)
ESTIMATE_GAP_S = 3.0


def estimate_at(log: PositionLog, times: np.ndarray, shift: float) -> np.ndarray:
    """The broadcast positions of ``log`` (monitor seconds, minus ``shift``) at ``times``:
    linear between two broadcasts at most :data:`ESTIMATE_GAP_S` apart, NaN elsewhere."""
    out = np.full((len(times), 3), np.nan)
    if not log.times:
        return out
    t = np.asarray(log.times, float) - shift
    p = np.asarray(log.position, float).reshape(-1, 3)
    k = np.searchsorted(t, times, side="right")
    lo = np.clip(k - 1, 0, len(t) - 1)
    hi = np.clip(k, 0, len(t) - 1)
    inside = (k > 0) & (k < len(t)) & (t[hi] - t[lo] <= ESTIMATE_GAP_S)
    exact = (k > 0) & (np.abs(times - t[lo]) < 1e-9)
    for axis in range(3):
        out[:, axis] = np.interp(times, t, p[:, axis])
    out[~(inside | exact)] = np.nan
    return out


def radio_links(path: Path) -> list[RadioLinkStats]:
    """The counters ``sitl radio --stats-file`` wrote, for the links between vehicles (ids
    that are system ids); none when the file is missing."""
    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError):
        return []
    out = []
    for link in data.get("links", []):
        src, dst = str(link["src"]), str(link["dst"])
        if src.isdigit() and dst.isdigit():
            out.append(RadioLinkStats(int(src), int(dst), int(link["sent"]),
                                      int(link["delivered"]), float(link["longest_gap_s"])))
    return out


def _hover_targets(fleet: Any, member: Any, times: np.ndarray, shift: float,
                   epoch: float) -> np.ndarray | None:
    """A heli's hover target at ``times`` from its daemon's ``hover_target`` events (held
    between events), or None when it logged none."""
    events = fleet.daemon_events(member, "hover_target")
    if not events:
        return None
    t = np.asarray([float(e["t_monotonic"]) - epoch - shift for e in events])
    xyz = np.asarray([e["target"] for e in events], float).reshape(-1, 3)
    k = np.searchsorted(t, times, side="right") - 1
    out = np.full((len(times), 3), np.nan)
    ok = k >= 0
    out[ok] = xyz[k[ok]]
    return out


def _vehicle(fleet: Any, m: Any, shift: float, until: float) -> VehicleTrace:
    monitor = fleet.monitor
    log = monitor.positions.get(m.sysid, PositionLog())
    if m.record is None:
        return VehicleTrace(
            sysid=m.sysid, kind=m.kind, role=m.role, times=np.asarray(log.times, float),
            position=np.asarray(log.position, float).reshape(-1, 3),
            velocity=np.asarray(log.velocity, float).reshape(-1, 3),
            heading=np.asarray(log.heading, float))
    truth = read_truth(m.record)
    times = truth.times - monitor.t0 - shift
    keep = (times >= 0.0) & (times <= until)
    times = times[keep]
    extra: dict[str, np.ndarray] = {"crashed": truth.crashed[keep],
                                    "estimate": estimate_at(log, times, shift)}
    if m.kind == "heli":
        ch = int(m.cfg.airframe.servos.throttle.channel)
        extra["throttle_us"] = truth.channel(ch)[keep]
        extra["rotor_rpm"] = truth.rotor_rpm[keep]
        target = _hover_targets(fleet, m, times, shift, monitor.t0)
        if target is not None:
            extra["target"] = target
    else:
        extra["steering_us"] = truth.channel(1)[keep]
        extra["throttle_us"] = truth.channel(3)[keep]
    return VehicleTrace(sysid=m.sysid, kind=m.kind, role=m.role, times=times,
                        position=truth.position[keep], velocity=truth.velocity[keep],
                        heading=truth.heading[keep], extra=extra)


def _formation(fleet: Any, shift: float, until: float) -> FormationTrace:
    fl = fleet.monitor.formations
    times = np.asarray(fl.times, float) - shift
    keep = (times >= 0.0) & (times <= until)
    if fl.widths:
        widths = np.asarray(fl.widths, float).reshape(-1, 3)[keep]
        dr_in, dr_out, dr_avoid = widths[:, 0], widths[:, 1], widths[:, 2]
    else:
        p = fleet.formation_params()
        dr_in, dr_out, dr_avoid = float(p.dr_in), float(p.dr_out), float(p.dr_avoid)
    return FormationTrace(
        times=times[keep], center=np.asarray(fl.center, float).reshape(-1, 2)[keep],
        heading=np.asarray(fl.heading, float)[keep], r_star=np.asarray(fl.r_star, float)[keep],
        gamma=np.asarray(fl.gamma, float)[keep], dr_in=dr_in, dr_out=dr_out, dr_avoid=dr_avoid)


def _waypoints(fleet: Any) -> np.ndarray | None:
    for m in fleet.members:
        if m.role == "alpha":
            wps = m.cfg.flight_plan.waypoints
            return np.asarray([tuple(w) for w in wps], dtype=float).reshape(-1, 3)
    return None


def _road(fleet: Any) -> np.ndarray | None:
    for m in fleet.members:
        if m.role == "convoy" and m.cfg.convoy is not None:
            pts = [(w.x, w.y) if not w.is_geodetic else
                   tuple(fleet.geo.to_enu(w.lat, w.lon, fleet.origin.alt)[:2])
                   for w in m.cfg.convoy.waypoints]
            return np.asarray(pts, dtype=float).reshape(-1, 2)
    return None


def fleet_trace(fleet: Any, convoy_clearance_m: float | None = None,
                until: float = math.inf) -> Trace:
    """The run of ``fleet`` (a :class:`sitl.realtime.fleet.RealtimeFleet`) as a trace (module
    docstring), its recorded vehicles' samples up to ``until`` seconds from the start."""
    recorded = all(m.record is not None for m in fleet.members)
    shift = float(fleet.ready_at) if recorded and fleet.ready_at is not None else 0.0
    with fleet.monitor.lock:
        vehicles = {m.sysid: _vehicle(fleet, m, shift, until) for m in fleet.members}
        formation = _formation(fleet, shift, until)
    radio = radio_links(fleet.radio_stats) if recorded else []
    return Trace(vehicles=vehicles, formation=formation, radio=radio,
                 waypoints=_waypoints(fleet), road=_road(fleet),
                 convoy_clearance_m=convoy_clearance_m)
