"""Telemetry logs in the standard tlog format, and a trace rebuilt from one.

A tlog is a sequence of records, each an 8-byte big-endian count of microseconds since the Unix
epoch followed by one raw MAVLink packet (v1 or v2, signed or not), exactly the bytes on the wire
(:mod:`companion.link.tlog` writes and splits them; ``TlogError`` and ``iter_records`` are
importable from here too). pymavlink's ``mavutil.mavlink_connection(path)`` and
``mavlogdump.py`` read it (FORMATION too after ``companion dialect install``, with
``--dialect hybridswarm``).

The world calls :meth:`TlogWriter.write` with its simulated time for every packet on the field
bus and the vehicle links; simulated time ``t`` is stored as ``epoch_s + t``. :func:`read_messages`
decodes a tlog with the project's dialect (FORMATION included), :func:`trace_from_tlog` rebuilds
a :class:`sitl.trace.Trace` from the GLOBAL_POSITION_INT and FORMATION messages, so the report's
metrics can be recomputed from the telemetry alone.
"""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Mapping
from datetime import UTC, datetime
from pathlib import Path
from types import ModuleType
from typing import Any

import numpy as np

from companion.link.geo import GeoFrame
from companion.link.tlog import TlogError as TlogError
from companion.link.tlog import TlogWriter as _TlogWriter
from companion.link.tlog import iter_records
from sitl.trace import FormationTrace, Trace, VehicleTrace

#: Default epoch of simulated time zero: 2024-01-01T00:00:00Z.
DEFAULT_EPOCH_S = datetime(2024, 1, 1, tzinfo=UTC).timestamp()
_HEARTBEAT_KIND = {4: "heli", 10: "rover"}  # MAV_TYPE_HELICOPTER, MAV_TYPE_GROUND_ROVER


class TlogWriter(_TlogWriter):
    """:class:`companion.link.tlog.TlogWriter` with simulated time zero at
    :data:`DEFAULT_EPOCH_S` unless ``epoch_s`` says otherwise."""

    def __init__(self, path: str | Path, epoch_s: float = DEFAULT_EPOCH_S, append: bool = False):
        super().__init__(path, epoch_s, append)


def project_dialect() -> ModuleType:
    """The project's pymavlink dialect module (common.xml plus FORMATION)."""
    from companion.link.dialect import hybridswarm

    return hybridswarm


def read_messages(
    path: str | Path, dialect: ModuleType | None = None, epoch_s: float = DEFAULT_EPOCH_S
) -> list[tuple[float, Any]]:
    """Decode every record with ``dialect`` (default :func:`project_dialect`): a list of
    ``(simulated_time_s, message)``. Records the dialect cannot decode (bad CRC, unknown id) are
    skipped; signatures are not checked (the tlog holds no key)."""
    mod = dialect or project_dialect()
    mav = mod.MAVLink(None)
    mav.robust_parsing = True
    epoch_us = round(epoch_s * 1e6)
    out = []
    for usec, packet in iter_records(path):
        for msg in mav.parse_buffer(packet) or []:
            if msg.get_type() != "BAD_DATA":
                out.append(((usec - epoch_us) * 1e-6, msg))
    return out


def read_with_mavutil(path: str | Path) -> list[tuple[float, Any]]:
    """Read the tlog the way pymavlink's tools do (``mavutil.mavlink_connection``, MAVLink 2,
    ardupilotmega dialect): ``(unix_time_s, message)`` for every message it decodes."""
    os.environ.setdefault("MAVLINK20", "1")
    from pymavlink import mavutil

    if getattr(mavutil.mavlink, "WIRE_PROTOCOL_VERSION", "") != "2.0":
        mavutil.set_dialect(mavutil.current_dialect)
    conn = mavutil.mavlink_connection(str(path), robust_parsing=True)
    out = []
    try:
        while True:
            msg = conn.recv_match(blocking=False)
            if msg is None:
                break
            if msg.get_type() != "BAD_DATA":
                out.append((msg._timestamp, msg))
    finally:
        conn.close()
    return out


def mavlogdump(path: str | Path, *args: str, timeout_s: float = 60.0) -> str:
    """Run pymavlink's ``mavlogdump.py`` (from this interpreter's bin directory) on the tlog and
    return what it prints; raises ``subprocess.CalledProcessError`` when it fails."""
    script = Path(sys.executable).parent / "mavlogdump.py"
    done = subprocess.run(
        [sys.executable, str(script), *args, str(path)],
        capture_output=True,
        text=True,
        timeout=timeout_s,
        check=True,
    )
    return done.stdout


def _enu(geo: Any, lat: np.ndarray, lon: np.ndarray, alt: np.ndarray) -> np.ndarray:
    """Geodetic degrees/metres -> ENU (N, 3) with a GeoFrame-like object or (lat0, lon0, alt0)."""
    if not hasattr(geo, "to_enu"):
        geo = GeoFrame(*(tuple(geo) + (0.0,))[:3])
    return np.asarray(geo.to_enu(lat, lon, alt), dtype=float).reshape(-1, 3)


def _keep_first(keys: list[tuple]) -> np.ndarray:
    seen: set[tuple] = set()
    keep = np.zeros(len(keys), bool)
    for k, key in enumerate(keys):
        if key not in seen:
            seen.add(key)
            keep[k] = True
    return keep


def trace_from_tlog(
    path: str | Path,
    geo: Any,
    *,
    epoch_s: float = DEFAULT_EPOCH_S,
    roles: Mapping[int, str] | None = None,
    kinds: Mapping[int, str] | None = None,
    params: Any = None,
    formation_sysid: int | None = None,
    component: int | None = None,
    dialect: ModuleType | None = None,
    waypoints: np.ndarray | None = None,
    road: np.ndarray | None = None,
    convoy_clearance_m: float | None = None,
) -> Trace:
    """Rebuild a :class:`~sitl.trace.Trace` from a tlog's GLOBAL_POSITION_INT and FORMATION.

    ``geo`` is the field origin: a ``companion.link.geo.GeoFrame`` (anything with
    ``to_enu(lat, lon, alt)``) or a ``(lat0, lon0[, alt0])`` tuple. Times are simulated seconds
    (record time minus ``epoch_s``). A message seen twice (the same ``time_boot_ms`` from the same
    system, e.g. on a vehicle link and on the field bus) is kept once; ``component`` keeps only
    messages from that component id.

    The formation is the FORMATION broadcasts of ``formation_sysid`` (default: the first sender);
    its band widths come from the messages. Without FORMATION messages it is the position of
    ``formation_sysid`` (required then, or the vehicle whose role is ``alpha``) with ``params``'s
    ``r_star``, ``gamma``, widths and the leader's heading. ``roles`` default to ``alpha`` for the
    formation sender, ``beta`` otherwise; ``kinds`` to HEARTBEAT's MAV_TYPE (helicopter or rover).

    The tlog carries the sensed positions the vehicles broadcast, not the truth, and no hover
    targets, radio counters or servo outputs: those parts of the trace stay empty.
    """
    msgs = read_messages(path, dialect, epoch_s)
    roles = dict(roles or {})
    kinds = dict(kinds or {})
    gpi: dict[int, list[tuple]] = {}
    form: dict[int, list[tuple]] = {}
    for t, m in msgs:
        src, comp = m.get_srcSystem(), m.get_srcComponent()
        if component is not None and comp != component:
            continue
        kind = m.get_type()
        if kind == "GLOBAL_POSITION_INT":
            row = (t, m.time_boot_ms, m.lat, m.lon, m.alt, m.vx, m.vy, m.vz, m.hdg)
            gpi.setdefault(src, []).append(row)
        elif kind == "FORMATION":
            row = (
                t,
                m.time_boot_ms,
                m.seq,
                m.lat,
                m.lon,
                m.alt,
                m.heading,
                m.r_star,
                m.gamma,
                m.dr_in,
                m.dr_out,
                m.dr_avoid,
            )
            form.setdefault(src, []).append(row)
        elif kind == "HEARTBEAT" and src not in kinds and m.type in _HEARTBEAT_KIND:
            kinds[src] = _HEARTBEAT_KIND[m.type]

    vehicles: dict[int, VehicleTrace] = {}
    for sysid, rows in gpi.items():
        rows = [rows[k] for k in np.flatnonzero(_keep_first([r[1:2] for r in rows]))]
        a = np.array(rows, dtype=float)
        a = a[np.argsort(a[:, 0], kind="stable")]
        pos = _enu(geo, a[:, 2] * 1e-7, a[:, 3] * 1e-7, a[:, 4] * 1e-3)
        vel = np.column_stack([a[:, 6], a[:, 5], -a[:, 7]]) / 100.0  # NED cm/s -> ENU m/s
        hdg = np.where(a[:, 8] == 65535, np.nan, np.pi / 2 - np.radians(a[:, 8] / 100.0))
        hdg = np.angle(np.exp(1j * hdg))
        vehicles[sysid] = VehicleTrace(
            sysid, kinds.get(sysid, "unknown"), "beta", a[:, 0], pos, vel, hdg
        )

    senders = sorted(form)
    leader = formation_sysid
    if leader is None:
        leader = (
            senders[0] if senders else next((s for s, r in roles.items() if r == "alpha"), None)
        )
    if leader is not None and leader in form:
        rows = form[leader]
        rows = [rows[k] for k in np.flatnonzero(_keep_first([r[1:3] for r in rows]))]
        a = np.array(rows, dtype=float)
        a = a[np.argsort(a[:, 0], kind="stable")]
        center = _enu(geo, a[:, 3] * 1e-7, a[:, 4] * 1e-7, a[:, 5] * 1e-3)[:, :2]
        formation = FormationTrace(
            a[:, 0],
            center,
            a[:, 6],
            a[:, 7],
            a[:, 8],
            float(a[-1, 9]),
            float(a[-1, 10]),
            float(a[-1, 11]),
        )
    elif leader is not None and leader in vehicles and params is not None:
        v = vehicles[leader]
        n = len(v.times)
        formation = FormationTrace(
            v.times,
            v.position[:, :2].copy(),
            np.nan_to_num(v.heading),
            np.full(n, float(params.r_star)),
            np.full(n, float(params.gamma)),
            float(params.dr_in),
            float(params.dr_out),
            float(params.dr_avoid),
        )
    else:
        raise ValueError(
            "no FORMATION messages: pass formation_sysid (or an alpha in roles) and params"
        )
    for sysid, v in vehicles.items():
        v.role = roles.get(sysid, "alpha" if sysid == leader else "beta")
    return Trace(vehicles, formation, [], waypoints, road, convoy_clearance_m)
