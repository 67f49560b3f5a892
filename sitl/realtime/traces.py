"""A real-time run as a :class:`sitl.trace.Trace`, the form the metrics and figures take.

The lockstep world samples each vehicle's truth and its companion's estimate at every
recording tick (``sitl.world.World.record_unit``). In real time (:func:`fleet_trace`):

* **truth**: each ``sitl vehicle`` recorded it (:mod:`sitl.realtime.recording`): position,
  velocity, heading, crashed, and the outputs the world records (a heli's throttle channel and
  rotor speed, a rover's or copter's channels 1 and 3);
* **estimate**: each companion's own position estimate (NaN while it has none valid) and
* **hover target**: a helicopter's, both as its daemon's node held them, logged by the
  daemon's observer (:mod:`sitl.realtime.observed`) and taken at each truth sample as the
  latest logged before it;
* **formation**: every FORMATION the monitor heard, with its band widths;
* **radio**: the per-link counters ``sitl radio`` wrote at exit (links between vehicles only).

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
from sitl.realtime.observed import read_observed
from sitl.realtime.recording import read_truth
from sitl.trace import FormationTrace, RadioLinkStats, Trace, VehicleTrace

__all__ = ["fleet_trace", "radio_links"]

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


def _observed(member: Any, times: np.ndarray, shift: float, epoch: float
              ) -> tuple[np.ndarray, np.ndarray]:
    """The companion's own position and target at ``times`` from its observer file (the
    latest logged before each time; NaN before the first and without a file)."""
    own = np.full((len(times), 3), np.nan)
    aim = np.full((len(times), 3), np.nan)
    if member.observe is None:
        return own, aim
    t, xyz, target = read_observed(member.observe)
    k = np.searchsorted(t - epoch - shift, times, side="right") - 1
    ok = k >= 0
    own[ok] = xyz[k[ok]]
    aim[ok] = target[k[ok]]
    return own, aim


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
    own, aim = _observed(m, times, shift, monitor.t0)
    extra: dict[str, np.ndarray] = {"crashed": truth.crashed[keep], "estimate": own}
    if m.kind == "heli":
        ch = int(m.cfg.airframe.servos.throttle.channel)
        extra["throttle_us"] = truth.channel(ch)[keep]
        extra["rotor_rpm"] = truth.rotor_rpm[keep]
        extra["target"] = aim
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
