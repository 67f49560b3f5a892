"""Watching a real-time run from outside: the field bus as the radio forwards it, and probes
of the simulated vehicles' own telemetry.

:class:`BusMonitor` listens on the port ``sitl radio`` forwards every datagram to, verifies the
fleet's signature and records every GLOBAL_POSITION_INT (converted to ENU around the field
origin) and FORMATION; :class:`VehicleProbe` connects as a second client to a ``sitl vehicle``'s
port and reads its heartbeat, position and RC channels (:class:`VehicleSnapshot`), to judge the
vehicles after their daemons stop. Neither ever sends on the bus.
"""

from __future__ import annotations

import math
import select
import socket
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.geo import GeoFrame, cdeg_to_enu_heading, ned_to_enu
from companion.link.transport import MemoryEndpoint
from companion.nodes.common import bus_signing
from sitl.realtime.processes import LOOPBACK, NotifyListener

__all__ = ["MONITOR_SYSID", "PROBE_SYSID", "BusMonitor", "FormationLog", "PositionLog",
           "VehicleProbe", "VehicleSnapshot"]

#: system id the monitor and the probes use (they never send on the bus)
MONITOR_SYSID = 250
PROBE_SYSID = 254


@dataclass
class PositionLog:
    """Positions of one vehicle as received on the bus (monitor time, ENU)."""

    times: list[float] = field(default_factory=list)
    position: list[np.ndarray] = field(default_factory=list)
    velocity: list[np.ndarray] = field(default_factory=list)
    heading: list[float] = field(default_factory=list)


@dataclass
class FormationLog:
    """FORMATION messages received (monitor time)."""

    times: list[float] = field(default_factory=list)
    leader: list[int] = field(default_factory=list)
    center: list[np.ndarray] = field(default_factory=list)
    heading: list[float] = field(default_factory=list)
    r_star: list[float] = field(default_factory=list)
    gamma: list[float] = field(default_factory=list)
    widths: list[tuple[float, float, float]] = field(default_factory=list)


class BusMonitor:
    """Listens on a UDP port the radio forwards everything to, verifies the fleet signature and
    records every GLOBAL_POSITION_INT and FORMATION. Runs in a thread (:meth:`start`).

    ``cfg`` is any daemon config of the fleet (field origin and ``links.bus.signing``). ``tap``
    (``tap(t, datagram)``) gets every datagram received, e.g. a tlog writer.
    """

    def __init__(self, cfg: Any, port: int = 0, tap: Callable[[float, bytes], None] | None = None,
                 notify: Iterable[NotifyListener] = ()) -> None:
        o = cfg.field.origin
        self.geo = GeoFrame(o.lat, o.lon, o.alt)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, port))
        self.sock.setblocking(False)
        self.port = self.sock.getsockname()[1]
        self.endpoint = MemoryEndpoint()
        self.bus = FieldBus(self.endpoint, MONITOR_SYSID, signing=bus_signing(cfg, time.time),
                            geo=self.geo)
        self.tap = tap
        self.notify = list(notify)
        self.positions: dict[int, PositionLog] = {}
        self.formations = FormationLog()
        self.datagrams = 0
        self.t0 = time.monotonic()
        self.lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def now(self) -> float:
        """Seconds since the monitor was made (the time axis of everything it records)."""
        return time.monotonic() - self.t0

    def poll(self, max_wait: float = 0.02) -> None:
        try:
            readable, _, _ = select.select([self.sock], [], [], max_wait)
        except (OSError, ValueError):
            return
        now = self.now()
        for n in self.notify:
            n.drain(now)
        if not readable:
            return
        for _ in range(2000):
            try:
                data = self.sock.recv(65536)
            except (BlockingIOError, InterruptedError):
                break
            except OSError:
                break
            self.datagrams += 1
            if self.tap is not None:
                self.tap(now, data)
            self.endpoint.inject(data)
        with self.lock:
            for msg in self.bus.poll(now):
                self._record(msg, now)

    def _record(self, msg: Any, now: float) -> None:
        kind = msg.get_type()
        if kind == "GLOBAL_POSITION_INT":
            log = self.positions.setdefault(msg.get_srcSystem(), PositionLog())
            log.times.append(now)
            log.position.append(self.geo.position_from_int(msg.lat, msg.lon, msg.alt))
            log.velocity.append(ned_to_enu(np.array([msg.vx, msg.vy, msg.vz], float) / 100.0))
            log.heading.append(cdeg_to_enu_heading(msg.hdg) if msg.hdg != 65535 else math.nan)
        elif kind == "FORMATION":
            f = self.bus.formations.get(msg.leader_sysid)
            if f is None or f.received_at != now:
                return
            fl = self.formations
            fl.times.append(now)
            fl.leader.append(int(msg.leader_sysid))
            fl.center.append(np.asarray(f.center, float)[:2])
            fl.heading.append(float(f.heading))
            fl.r_star.append(float(f.r_star))
            fl.gamma.append(float(f.gamma))
            fl.widths.append((float(f.dr_in), float(f.dr_out), float(f.dr_avoid)))

    def counters(self) -> dict[str, int]:
        with self.lock:
            return {"datagrams": self.datagrams, **self.bus.counters()}

    def latest(self, sysid: int) -> tuple[float, np.ndarray, np.ndarray] | None:
        """(time, position, velocity) last received from ``sysid``."""
        with self.lock:
            log = self.positions.get(sysid)
            if log is None or not log.times:
                return None
            return log.times[-1], log.position[-1].copy(), log.velocity[-1].copy()

    def serve(self) -> None:
        while not self._stop.is_set():
            self.poll()

    def start(self) -> BusMonitor:
        self._thread = threading.Thread(target=self.serve, name="bus-monitor", daemon=True)
        self._thread.start()
        return self

    def close(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=2.0)
        self.sock.close()


@dataclass
class VehicleSnapshot:
    """What a vehicle's own telemetry said, read by a :class:`VehicleProbe`."""

    sysid: int
    heartbeat: bool = False
    armed: bool | None = None
    custom_mode: int | None = None
    ground_speed_mps: float | None = None
    height_m: float | None = None
    overrides: dict[int, int] = field(default_factory=dict)
    rc_seen: bool = False

    def as_dict(self) -> dict[str, Any]:
        return {"sysid": self.sysid, "heartbeat": self.heartbeat, "armed": self.armed,
                "custom_mode": self.custom_mode, "ground_speed_mps": self.ground_speed_mps,
                "height_m": self.height_m, "overrides": dict(self.overrides),
                "rc_seen": self.rc_seen}


class VehicleProbe:
    """A second client of a ``sitl vehicle`` (its ``udpin`` port answers every client)."""

    def __init__(self, port: int, sysid: int) -> None:
        from pymavlink import mavutil

        self.sysid = sysid
        self.conn = mavutil.mavlink_connection(f"udpout:{LOOPBACK}:{port}",
                                               source_system=PROBE_SYSID, source_component=190)

    def snapshot(self, timeout: float = 3.0) -> VehicleSnapshot:
        """Heartbeat, position and RC channels of the vehicle (within ``timeout`` seconds)."""
        snap = VehicleSnapshot(self.sysid)
        seen: set[str] = set()
        end = time.monotonic() + timeout
        next_hb = 0.0
        while time.monotonic() < end and not {"HEARTBEAT", "GLOBAL_POSITION_INT",
                                              "RC_CHANNELS"} <= seen:
            if time.monotonic() >= next_hb:
                self.conn.mav.heartbeat_send(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                             0, 0, 0)
                next_hb = time.monotonic() + 0.5
            msg = self.conn.recv_match(blocking=True, timeout=0.1)
            if msg is None or msg.get_srcSystem() != self.sysid:
                continue
            kind = msg.get_type()
            if kind == "HEARTBEAT" and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
                snap.heartbeat = True
                snap.armed = bool(msg.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
                snap.custom_mode = int(msg.custom_mode)
            elif kind == "GLOBAL_POSITION_INT":
                snap.ground_speed_mps = math.hypot(msg.vx, msg.vy) / 100.0
                snap.height_m = msg.relative_alt / 1000.0
            elif kind == "RC_CHANNELS":
                snap.rc_seen = True
                snap.overrides = {ch: int(getattr(msg, f"chan{ch}_raw"))
                                  for ch in range(1, 19)
                                  if int(getattr(msg, f"chan{ch}_raw")) != 65535}
            else:
                continue
            seen.add(kind)
        return snap

    def close(self) -> None:
        self.conn.close()
