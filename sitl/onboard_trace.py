"""A run's :class:`sitl.trace.Trace` rebuilt from the vehicles' onboard logs.

Each vehicle's log (:mod:`sitl.onboard_read`) is replayed, in the order and at the times it was
written, into the very link objects its node read them with: its autopilot's telemetry into a
:class:`companion.link.vehicle.VehicleTelemetry` (the own position estimate, valid by the node's
freshness and GPS-fix rules), what it heard on the field bus into a
:class:`companion.link.fieldbus.FieldBus` (the leader's latest FORMATION, the peers' positions;
the same ordering and sanity checks). Sampled on a common grid of ``rate_hz`` from the time zero
``t0``:

* every vehicle's track is its own estimate (NaN while it had no valid fix): the logs hold no
  truth, so ``position`` and ``extra["estimate"]`` are the same series; a leader without a log
  of its own gets the positions its followers heard;
* the formation is the one the first follower (lowest system id) steered by, by the rules of
  :class:`companion.ugv.core.UgvCore` with a fresh broadcast: the latest FORMATION of its leader
  no older than ``leader_timeout_s``, its centre carried forward by the broadcast velocity over
  its age (at most ``leader_timeout_s``), its heading through
  :class:`companion.formation.heading.HeadingHold` (``heading_rate_deg_s``, ``heading_hold_s``;
  rate None: the broadcast heading). While the broadcast is stale the last one is held (the core
  steers round the leader's own position meanwhile, which this does not rebuild; the metrics'
  trace holds its last formation too once the follower holds).

Roles: the vehicle the FORMATION messages name as leader is ``alpha`` (``convoy`` for an
enclosing-ellipse broadcast), every other ``beta``; ``roles`` overrides. Kinds come from each
autopilot's HEARTBEAT type.
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.formation.heading import HeadingHold
from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.geo import GeoFrame
from companion.link.mavlink import CompanionMAVLink
from companion.link.transport import MemoryEndpoint
from companion.link.vehicle import VehicleTelemetry
from sitl.onboard_read import COMPANION_COMPONENT, GCS_SYSID, VehicleLog, frame_ids
from sitl.trace import FormationTrace, Trace, VehicleTrace

__all__ = ["ReplayOptions", "onboard_trace", "time_zero"]

_FORMATION = mavlink.MAVLINK_MSG_ID_FORMATION
_RC_OVERRIDE = mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE
_HEARTBEAT = mavlink.MAVLINK_MSG_ID_HEARTBEAT
_POSITION = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
#: the autopilot messages the own estimate and its validity come from (VehicleTelemetry: the
#: position, the GPS fix, the heading, armed and mode); the rest change none of them
_OWN = frozenset({_HEARTBEAT, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
                  mavlink.MAVLINK_MSG_ID_ATTITUDE, _POSITION})
_KINDS = {mavlink.MAV_TYPE_HELICOPTER: "heli", mavlink.MAV_TYPE_GROUND_ROVER: "rover",
          mavlink.MAV_TYPE_QUADROTOR: "copter", mavlink.MAV_TYPE_HEXAROTOR: "copter",
          mavlink.MAV_TYPE_OCTOROTOR: "copter"}
#: the heli's throttle channel (docs/architecture.md, "Conventions")
HELI_THROTTLE_CHANNEL = 8


@dataclass(frozen=True)
class ReplayOptions:
    """What the logs do not hold and the replay needs: the field origin (None: the first
    position a log holds), the grid rate, and the follower's rules (the config defaults:
    ``links.vehicle.timeout_s``, ``leader.timeout_s``, ``formation.beyond_paper``)."""

    origin: tuple[float, float, float] | None = None
    rate_hz: float = 10.0
    position_timeout_s: float = 1.0
    leader_timeout_s: float = 1.0
    heading_rate_deg_s: float | None = 10.0
    heading_hold_s: float = 10.0
    leader: int | None = None
    roles: dict[int, str] = field(default_factory=dict)


def time_zero(logs: dict[int, VehicleLog]) -> int:
    """Time zero of the report (Unix microseconds): the earliest daemon start the file names
    give, else the earliest record."""
    starts = [log.start for log in logs.values() if log.start is not None]
    if starts:
        return round(min(starts) * 1e6)
    firsts = [log.records[0][0] for log in logs.values() if log.records]
    if not firsts:
        raise ValueError("the onboard logs hold no records")
    return min(firsts)


def _decode(mav: Any, packet: bytes) -> Any:
    try:
        return mav.decode(bytearray(packet))
    except Exception:  # noqa: BLE001 - pymavlink raises several kinds for a bad frame
        return None


def _first_origin(logs: dict[int, VehicleLog]) -> tuple[float, float, float]:
    mav = mavlink.MAVLink(None)
    for log in logs.values():
        for _, packet in log.records:
            if frame_ids(packet)[2] == mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
                msg = _decode(mav, packet)
                if msg is not None:
                    return msg.lat * 1e-7, msg.lon * 1e-7, msg.alt * 1e-3
    raise ValueError("no GLOBAL_POSITION_INT in the onboard logs: give the field origin")


def _leader(logs: dict[int, VehicleLog], wanted: int | None) -> tuple[int | None, bool]:
    """The formation leader the FORMATION messages name (the most named), and whether it
    broadcasts an enclosing ellipse (a convoy lead)."""
    mav = mavlink.MAVLink(None)
    named: Counter[int] = Counter()
    enclosing: dict[int, bool] = {}
    for log in logs.values():
        seen = 0
        for _, packet in log.records:
            if frame_ids(packet)[2] != _FORMATION:
                continue
            msg = _decode(mav, packet)
            if msg is None:
                continue
            named[msg.leader_sysid] += 1
            enclosing[msg.leader_sysid] = bool(
                msg.flags & mavlink.HYBRIDSWARM_FORMATION_FLAGS_ENCLOSING_ELLIPSE)
            seen += 1
            if seen >= 50:
                break
    leader = wanted if wanted is not None else (named.most_common(1)[0][0] if named else None)
    return leader, enclosing.get(leader, False) if leader is not None else False


class _Replay:
    """One vehicle's log played into its link objects, sampled on the grid."""

    def __init__(self, log: VehicleLog, geo: GeoFrame, t0_us: int, opts: ReplayOptions,
                 leader: int | None) -> None:
        self.log = log
        self.sysid = log.sysid
        self.t0_us = t0_us
        self.opts = opts
        self.leader = leader
        self.telemetry = VehicleTelemetry(geo, autopilot_sysid=log.sysid,
                                          position_timeout=opts.position_timeout_s)
        self.bus = FieldBus(MemoryEndpoint(), log.sysid, geo=geo)
        self._vehicle_mav = CompanionMAVLink(None)
        self._plain = mavlink.MAVLink(None)
        self._next = 0
        self._last_override: bytes | None = None
        self._throttle_us = math.nan
        rate = opts.heading_rate_deg_s
        self.hold = None if rate is None else HeadingHold(math.radians(rate), opts.heading_hold_s)
        self.formation: tuple[np.ndarray, float, Any] | None = None
        #: the HEARTBEAT type each peer sent on the bus
        self.heard_types: dict[int, int] = {}

    def span_us(self) -> tuple[int, int]:
        return self.log.records[0][0] - self.t0_us, self.log.records[-1][0] - self.t0_us

    def advance(self, until_us: int) -> None:
        """Play every record stamped at or before ``until_us`` (relative to t0)."""
        records, k, t0 = self.log.records, self._next, self.t0_us
        bus = self.bus.endpoint
        while k < len(records) and records[k][0] - t0 <= until_us:
            usec, packet = records[k]
            now = (usec - t0) / 1e6
            src, comp, msgid = frame_ids(packet)
            if src == self.sysid and comp != COMPANION_COMPONENT:
                if msgid in _OWN:
                    self.telemetry.update_all(self._vehicle_mav.feed(packet), now)
            elif src == GCS_SYSID:
                if msgid == _RC_OVERRIDE:
                    self._last_override = packet
            elif src != self.sysid and (msgid in (_FORMATION, _HEARTBEAT)
                                        or (msgid == _POSITION and src == self.leader)):
                bus.inject(packet)
                for msg in self.bus.poll(now):
                    if msg.get_type() == "HEARTBEAT":
                        self.heard_types[msg.get_srcSystem()] = int(msg.type)
            k += 1
        self._next = k

    def throttle_us(self) -> float:
        """The throttle pulse the companion last sent (NaN before any, or when released)."""
        if self._last_override is not None:
            msg = _decode(self._plain, self._last_override)
            value = getattr(msg, f"chan{HELI_THROTTLE_CHANNEL}_raw", 0) if msg else 0
            self._throttle_us = float(value) if 0 < value < 65534 else math.nan
            self._last_override = None
        return self._throttle_us

    def own(self, t: float) -> tuple[np.ndarray, np.ndarray, float]:
        """Position (NaN without a valid estimate), velocity and heading at ``t``."""
        s = self.telemetry.state(t)
        pos = np.asarray(s.position, dtype=float) if s.valid else np.full(3, np.nan)
        return pos, np.asarray(s.velocity, dtype=float), float(s.heading)

    def heard(self, sysid: int, t: float) -> np.ndarray:
        """Where this vehicle last heard ``sysid`` be (NaN when not within the leader
        timeout)."""
        peer = self.bus.peers.get(sysid)
        if peer is None or peer.age(t) > self.opts.leader_timeout_s:
            return np.full(3, np.nan)
        return np.asarray(peer.position, dtype=float)

    def formation_at(self, t: float) -> tuple[np.ndarray, float, Any] | None:
        """The formation in use at ``t`` (module docstring): centre (2,), heading, broadcast."""
        if self.leader is None:
            return None
        got = self.bus.formations.get(self.leader)
        timeout = self.opts.leader_timeout_s
        if got is None or got.age(t) > timeout:
            return self.formation
        center = np.asarray(got.center, dtype=float)[:2].copy()
        if got.velocity is not None:
            center += np.asarray(got.velocity, dtype=float)[:2] * min(max(got.age(t), 0.0),
                                                                      timeout)
        heading = got.heading if self.hold is None else self.hold.update(t, got.heading, None)
        self.formation = (center, float(heading), got)
        return self.formation

    def kind(self, sysid: int | None = None) -> str:
        """This vehicle's kind from its autopilot's HEARTBEAT, or a peer's from its bus one."""
        if sysid is None:
            return _KINDS.get(self.telemetry.health.mav_type, "unknown")
        return _KINDS.get(self.heard_types.get(sysid, -1), "unknown")


def _grid(first_us: int, last_us: int, rate: float) -> np.ndarray:
    """``k / rate`` for every ``k`` from the first to the last record (seconds after t0)."""
    k0 = math.ceil(first_us * rate / 1e6 - 1e-9)
    k1 = math.floor(last_us * rate / 1e6 + 1e-9)
    return np.arange(k0, k1 + 1) / rate


def onboard_trace(logs: dict[int, VehicleLog], opts: ReplayOptions | None = None
                  ) -> tuple[Trace, dict[str, Any]]:
    """The trace of the logs (module docstring) and what was assumed: ``t0_us``, ``origin``,
    ``leader``, ``formation_from`` (the follower whose formation the trace holds)."""
    opts = opts or ReplayOptions()
    logs = {s: log for s, log in logs.items() if log.records}
    if not logs:
        raise ValueError("the onboard logs hold no records")
    t0 = time_zero(logs)
    origin = opts.origin if opts.origin is not None else _first_origin(logs)
    geo = GeoFrame(*origin)
    leader, enclosing = _leader(logs, opts.leader)
    roles = {s: ("convoy" if enclosing else "alpha") if s == leader else "beta" for s in logs}
    roles.update({s: r for s, r in opts.roles.items() if s in logs})
    replays = {s: _Replay(log, geo, t0, opts, leader) for s, log in logs.items()}
    followers = sorted(s for s, r in roles.items() if r == "beta")
    lead_follower = followers[0] if followers else None
    spans = [r.span_us() for r in replays.values()]
    grid = _grid(min(a for a, _ in spans), max(b for _, b in spans), opts.rate_hz)
    rows: dict[int, list[tuple[float, np.ndarray, np.ndarray, float, float]]] = {
        s: [] for s in replays}
    heard: list[tuple[float, np.ndarray]] = []
    form_rows: list[tuple[float, np.ndarray, float, Any]] = []
    for t in grid:
        t_us = round(t * 1e6)
        for sysid, replay in replays.items():
            first, last = replay.span_us()
            replay.advance(t_us)
            if first <= t_us <= last:
                pos, vel, hdg = replay.own(t)
                rows[sysid].append((t, pos, vel, hdg, replay.throttle_us()))
        if lead_follower is not None:
            f = replays[lead_follower].formation_at(t)
            if f is not None:
                form_rows.append((t, *f))
            if leader is not None and leader not in replays:
                heard.append((t, replays[lead_follower].heard(leader, t)))
    vehicles = {s: _vehicle_trace(s, replays[s].kind(), roles[s], rows[s]) for s in replays}
    if heard and leader is not None:
        vehicles[leader] = _vehicle_trace(
            leader, replays[lead_follower].kind(leader), "convoy" if enclosing else "alpha",
            [(t, p, np.full(3, np.nan), math.nan, math.nan) for t, p in heard])
    info = {"t0_us": t0, "origin": list(origin), "leader": leader,
            "formation_from": lead_follower, "rate_hz": opts.rate_hz,
            "leader_track": "own log" if leader in replays else "as its followers heard it"}
    return Trace(vehicles, _formation_trace(form_rows)), info


def _vehicle_trace(sysid: int, kind: str, role: str,
                   rows: list[tuple[float, np.ndarray, np.ndarray, float, float]]
                   ) -> VehicleTrace:
    times = np.array([r[0] for r in rows], dtype=float)
    pos = np.array([r[1] for r in rows], dtype=float).reshape(-1, 3)
    vel = np.array([r[2] for r in rows], dtype=float).reshape(-1, 3)
    hdg = np.array([r[3] for r in rows], dtype=float)
    extra = {"estimate": pos.copy()}
    if kind == "heli":
        extra["throttle_us"] = np.array([r[4] for r in rows], dtype=float)
    return VehicleTrace(sysid, kind, role, times, pos, vel, hdg, extra)


def _formation_trace(rows: list[tuple[float, np.ndarray, float, Any]]) -> FormationTrace:
    if not rows:
        empty = np.zeros(0)
        return FormationTrace(empty, np.zeros((0, 2)), empty, empty, empty)
    got = [r[3] for r in rows]
    return FormationTrace(
        times=np.array([r[0] for r in rows], dtype=float),
        center=np.array([r[1] for r in rows], dtype=float).reshape(-1, 2),
        heading=np.array([r[2] for r in rows], dtype=float),
        r_star=np.array([g.r_star for g in got], dtype=float),
        gamma=np.array([g.gamma for g in got], dtype=float),
        dr_in=np.array([g.dr_in for g in got], dtype=float),
        dr_out=np.array([g.dr_out for g in got], dtype=float),
        dr_avoid=np.array([g.dr_avoid for g in got], dtype=float),
    )
