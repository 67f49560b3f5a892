"""Latency row: a UAV position broadcast to the UGV's next command on its vehicle link.

Real processes over UDP on loopback: the UGV companion daemon (``python -m
companion.daemons.ugv`` with configs/fleet/ugv-2.yaml, its ports moved to free ones in a temporary
copy) runs on its own; this process plays both its autopilot (HEARTBEAT armed in MANUAL,
GPS_RAW_INT 3D fix, GLOBAL_POSITION_INT and ATTITUDE at 20 Hz: a truck standing at the origin
facing east) and the UAV leader (signed HEARTBEAT and GLOBAL_POSITION_INT at 10 Hz on the field
bus, with the fleet key of configs/fleet/uav-1.yaml).

The leader jumps between (20, +20) and (20, -20) m at irregular intervals, so the truck's
field vector swings between 45 degrees left and right, and the daemon's RC_CHANNELS_OVERRIDE
steering pulse between below and above neutral. One sample = the time from sending the first
broadcast at the new position to receiving the first override steering toward it. It includes
the wait for the daemon's next loop step (20 Hz: up to 50 ms), so the target is one loop period
plus 5 ms. If the daemon cannot be started, the same node (companion.nodes.ugv.UgvNode) runs in a
thread of this process over the same UDP sockets, and the row's name says so.
"""

from __future__ import annotations

import math
import select
import shutil
import socket
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from benchmarks.common import Context, Row, at_most, stats
from companion.config import load_config
from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.transport import BusSocket
from companion.nodes.common import bus_signing, geo_frame
from companion.state import VehicleState

ROOT = Path(__file__).resolve().parent.parent
LEADER_AT = ((20.0, 20.0), (20.0, -20.0))


def _free_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    for s in socks:
        s.bind(("127.0.0.1", 0))
    ports = [s.getsockname()[1] for s in socks]
    for s in socks:
        s.close()
    return ports


def _write_config(tmp: Path, vehicle_port: int, bus_port: int, uav_port: int) -> Path:
    """configs/fleet/ugv-2.yaml with its links on the given loopback ports."""
    shutil.copytree(ROOT / "configs" / "formation", tmp / "formation")
    (tmp / "fleet").mkdir()
    doc = yaml.safe_load((ROOT / "configs" / "fleet" / "ugv-2.yaml").read_text(encoding="utf-8"))
    doc["links"]["vehicle"]["connection"] = f"udpout:127.0.0.1:{vehicle_port}"
    doc["links"]["bus"]["bind"] = f"127.0.0.1:{bus_port}"
    doc["links"]["bus"]["send_to"] = [f"127.0.0.1:{uav_port}"]
    doc.setdefault("logging", {})["level"] = "WARNING"
    path = tmp / "fleet" / "ugv-2.yaml"
    path.write_text(yaml.safe_dump(doc, sort_keys=False), encoding="utf-8")
    return path


class FakeAutopilot:
    """The truck's autopilot: a UDP socket the daemon's ``udpout`` link talks to."""

    def __init__(self, port: int, sysid: int, geo: Any) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)
        self.rx = mavlink.MAVLink(None)
        self.rx.robust_parsing = True
        self.peer: tuple[str, int] | None = None
        self.geo = geo
        self.t0 = time.monotonic()

    def telemetry(self) -> None:
        if self.peer is None:
            return
        ms = int((time.monotonic() - self.t0) * 1000) & 0xFFFFFFFF
        lat, lon, alt = self.geo.position_to_int(np.zeros(3))
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        msgs = [
            mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GROUND_ROVER,
                                              mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, 0,
                                              mavlink.MAV_STATE_ACTIVE, 3),
            mavlink.MAVLink_gps_raw_int_message(ms * 1000, 3, lat, lon, alt, 80, 100, 0, 9000,
                                                12),
            mavlink.MAVLink_global_position_int_message(ms, lat, lon, alt, 0, 0, 0, 0, 9000),
            mavlink.MAVLink_attitude_message(ms, 0.0, 0.0, math.pi / 2, 0.0, 0.0, 0.0),
        ]
        for m in msgs:
            self.sock.sendto(m.pack(self.mav), self.peer)

    def receive(self) -> list[tuple[float, Any]]:
        out = []
        while True:
            try:
                data, addr = self.sock.recvfrom(4096)
            except BlockingIOError:
                return out
            now = time.perf_counter()
            self.peer = addr
            for m in self.rx.parse_buffer(data) or []:
                out.append((now, m))

    def close(self) -> None:
        self.sock.close()


class Leader:
    """The UAV on the field bus: signed HEARTBEAT and GLOBAL_POSITION_INT."""

    def __init__(self, port: int, ugv_bus_port: int) -> None:
        cfg = load_config(ROOT / "configs" / "fleet" / "uav-1.yaml")
        self.endpoint = BusSocket(("127.0.0.1", port), [("127.0.0.1", ugv_bus_port)],
                                  int(cfg.vehicle.sysid), 191)
        self.bus = FieldBus(self.endpoint, int(cfg.vehicle.sysid), compid=191,
                            signing=bus_signing(cfg, time.time), geo=geo_frame(cfg),
                            mav_type=mavlink.MAV_TYPE_HELICOPTER)
        self.side = 0

    def broadcast(self, now: float) -> None:
        x, y = LEADER_AT[self.side]
        state = VehicleState(time=now, position=np.array([x, y, 10.0]), velocity=np.zeros(3),
                             heading=0.0, valid=True)
        self.bus.broadcast_position(state, now)

    def heartbeat(self, now: float) -> None:
        self.bus.broadcast_heartbeat(now)

    def drain(self) -> None:
        self.endpoint.poll()

    def close(self) -> None:
        self.endpoint.close()


def _steer_side(msg: Any) -> int | None:
    """+1 when the override steers right (leader south), 0 when left, None when neutral."""
    if msg.get_type() != "RC_CHANNELS_OVERRIDE":
        return None
    pulse = msg.chan1_raw
    if pulse in (0, 65535) or abs(pulse - 1500) < 20:
        return None
    return 1 if pulse > 1500 else 0


def _in_process(cfg_path: Path) -> tuple[threading.Thread, threading.Event]:
    """Fallback: the UGV node in a thread of this process, over the same UDP sockets."""
    from companion.link.transport import ConnectionEndpoint
    from companion.nodes.ugv import UgvNode

    cfg = load_config(cfg_path)
    v, b = cfg.links.vehicle, cfg.links.bus
    vehicle = ConnectionEndpoint(v.connection, int(v.gcs_sysid), int(v.component_id))
    bus = BusSocket(b.bind, b.send_to, int(cfg.vehicle.sysid), int(v.component_id))
    node = UgvNode(cfg, vehicle, bus, time.time)
    stop = threading.Event()
    period = 1.0 / float(cfg.loop_rate_hz)

    def loop() -> None:
        nxt = time.monotonic()
        while not stop.is_set():
            node.step(time.monotonic())
            nxt += period
            time.sleep(max(0.0, nxt - time.monotonic()))
        vehicle.close()
        bus.close()

    thread = threading.Thread(target=loop, daemon=True)
    thread.start()
    return thread, stop


def measure(flips: int, in_process: bool = False) -> tuple[np.ndarray, str, float]:
    """Latency samples (s), how the UGV ran, and its loop period (s)."""
    vehicle_port, bus_port, uav_port = _free_ports(3)
    tmp = Path(tempfile.mkdtemp(prefix="bench-latency-"))
    proc = None
    thread = stop = None
    ap = leader = None
    try:
        cfg_path = _write_config(tmp, vehicle_port, bus_port, uav_port)
        cfg = load_config(cfg_path)
        period = 1.0 / float(cfg.loop_rate_hz)
        ap = FakeAutopilot(vehicle_port, int(cfg.vehicle.sysid), geo_frame(cfg))
        leader = Leader(uav_port, bus_port)
        how = "daemon process"
        if not in_process:
            proc = subprocess.Popen([sys.executable, "-m", "companion.daemons.ugv", "--config",
                                     str(cfg_path)], cwd=ROOT, stdout=subprocess.DEVNULL,
                                    stderr=subprocess.PIPE)
        else:
            thread, stop = _in_process(cfg_path)
            how = "in-process node over UDP"
        rng = np.random.default_rng(0)
        samples: list[float] = []
        next_tel = next_pos = next_hb = time.perf_counter()
        flip_at: float | None = None
        next_flip = time.perf_counter() + 3.0
        deadline = time.perf_counter() + 20.0 + flips * 0.6
        while len(samples) < flips and time.perf_counter() < deadline:
            if proc is not None and proc.poll() is not None:
                err = proc.stderr.read().decode(errors="replace") if proc.stderr else ""
                raise RuntimeError(f"UGV daemon exited with {proc.returncode}: {err[-400:]}")
            now = time.perf_counter()
            if now >= next_tel:
                ap.telemetry()
                next_tel += 0.05
            if now >= next_hb:
                leader.heartbeat(time.time())
                next_hb += 1.0
            if now >= next_flip:
                leader.side = 1 - leader.side
                flip_at = time.perf_counter()
                leader.broadcast(time.time())
                next_pos = flip_at + 0.1
                next_flip = flip_at + 0.25 + float(rng.uniform(0.0, 0.1))
            elif now >= next_pos:
                leader.broadcast(time.time())
                next_pos += 0.1
            for t_rx, msg in ap.receive():
                side = _steer_side(msg)
                if flip_at is not None and side == leader.side and t_rx >= flip_at:
                    samples.append(t_rx - flip_at)
                    flip_at = None
            leader.drain()
            wait = max(0.0, min(next_tel, next_pos, next_flip, next_hb) - time.perf_counter())
            select.select([ap.sock], [], [], min(wait, 0.01))
        if len(samples) < max(5, flips // 4):
            raise RuntimeError(f"only {len(samples)} latency samples: the UGV did not respond")
        return np.array(samples), how, period
    finally:
        if proc is not None:
            proc.terminate()
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait()
        if stop is not None:
            stop.set()
            thread.join(timeout=5)
        for obj in (ap, leader):
            if obj is not None:
                obj.close()
        shutil.rmtree(tmp, ignore_errors=True)


def run(ctx: Context) -> list[Row]:
    """The latency row (see the module docstring)."""
    flips = ctx.pick(100, 30)
    try:
        samples, how, period = measure(flips)
    except (RuntimeError, OSError) as exc:
        ctx.notes.append(f"latency: daemon run failed ({exc}); measured in-process instead")
        samples, how, period = measure(flips, in_process=True)
    med, p99 = stats(samples, 1e3)
    limit = period * 1e3 + 5.0
    return [Row(f"latency: UAV broadcast -> UGV command ({how}, UDP loopback, "
                f"{len(samples)} samples)", "ms", med, p99, None, None,
                f"p99 <= {limit:g} ms (loop period + 5 ms)", at_most(p99, limit))]
