"""Real processes on loopback for the reliability tests: UGV daemons around a test-driven leader.

:func:`ugv_fleet` starts ``sitl radio``, one ``sitl vehicle --model rover`` and one ``companion
ugv`` per config (``sitl.realtime.RealtimeFleet``, every port free and on 127.0.0.1). The leader
(system id 1, the alpha the betas follow) is :class:`Leader`: the test itself, signing with the
fleet key exactly like a daemon, broadcasting HEARTBEAT, GLOBAL_POSITION_INT and FORMATION through
the radio. That keeps the leader still and known (no helicopter spool-up) while everything under
test is real: the daemons' sockets, parsers, signing checks, loops and the vehicles' autopilots.

Attacks and fuzz go straight to a daemon's bus port (where anyone on the field LAN can send) or
to its vehicle link's port (:func:`vehicle_link_port`, the daemon's ``udpout`` socket, found
through ``/proc``).
"""

from __future__ import annotations

import os
import socket
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.geo import GeoFrame
from companion.link.signing import FleetSigning, passphrase_key
from companion.link.transport import MemoryEndpoint
from companion.nodes.common import bus_signing
from companion.state import VehicleState
from sitl.realtime import LOOPBACK, Member, MemberSpec, RadioSettings, RealtimeFleet

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "configs" / "fleet"
ROVER = REPO / "configs" / "vehicles" / "emaxx.yaml"
LEADER_SYSID = 1
#: a rover's start pose (ENU m, heading deg) on the rear of the Table 1 ring around the origin
REAR_STARTS = {2: ((-7.0, 0.0), 0.0), 3: ((-4.5, 9.0), -30.0), 4: ((-4.5, -9.0), 30.0)}


def ugv_fleet(workdir: Path, sysids: Iterable[int] = (2,), *,
              starts: dict[int, tuple[tuple[float, float], float]] | None = None,
              gps_class: str | None = None) -> RealtimeFleet:
    """A fleet of UGV betas (configs/fleet/ugv-<id>.yaml) on an ideal radio (no loss, no
    jitter: nothing is reordered, so every drop counter moves only because of the test).
    ``gps_class`` replaces the E-Maxx model's receiver class (``sensors.gps.class``)."""
    starts = REAR_STARTS if starts is None else starts
    rover = ROVER if gps_class is None else _rover_with(workdir, gps_class)
    specs = [MemberSpec(FLEET / f"ugv-{s}.yaml", rover, starts[s][0], starts[s][1])
             for s in sysids]
    radio = RadioSettings(loss=0.0, latency_s=0.002, jitter_s=0.0)
    return RealtimeFleet(specs, workdir, radio=radio, physics_hz=100.0)


@contextmanager
def following(fleet: RealtimeFleet) -> Iterator[Leader]:
    """Start ``fleet``'s radio, bus monitor, vehicles and daemons around a signed leader (the
    test), and yield the leader; on the way out SIGTERM the daemons (each member's
    ``exit_status`` says how they ended) and close the leader."""
    fleet.start_radio()
    fleet.start_monitor()
    fleet.start_vehicles()
    leader = Leader(fleet)
    try:
        fleet.start_daemons()
        yield leader
    finally:
        fleet.stop_daemons(timeout=20.0)
        leader.close()


def exit_statuses(fleet: RealtimeFleet) -> dict[int, int | None]:
    """Each member's daemon exit status (after :func:`following`)."""
    return {m.sysid: m.exit_status for m in fleet.members}


def _rover_with(workdir: Path, gps_class: str) -> Path:
    """The E-Maxx model file with its receiver class replaced, written into ``workdir``."""
    data = yaml.safe_load(ROVER.read_text(encoding="utf-8"))
    data["sensors"]["gps"]["class"] = gps_class
    workdir.mkdir(parents=True, exist_ok=True)
    path = workdir / f"emaxx-{gps_class}.yaml"
    path.write_text(yaml.safe_dump(data), encoding="utf-8")
    return path


class Leader:
    """The alpha, played by the test: a genuine signed sender (fleet key, link id 1).

    ``position`` (ENU, m) is what it broadcasts; :meth:`step` sends what is due (10 Hz position,
    1 Hz heartbeat and formation) through the radio. :meth:`forge` and friends build the
    attacker's frames.
    """

    def __init__(self, fleet: RealtimeFleet, position: tuple[float, float] = (0.0, 0.0)) -> None:
        cfg = fleet.members[0].cfg
        self.cfg = cfg
        o = cfg.field.origin
        self.geo = GeoFrame(o.lat, o.lon, o.alt)
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind((LOOPBACK, 0))
        self.radio = (LOOPBACK, fleet.radio_port)
        self.capture: list[bytes] = []
        self.sending = True
        self.endpoint = MemoryEndpoint(deliver=self._send)
        self.signing = bus_signing(self._as_leader(cfg), time.time)
        self.bus = FieldBus(self.endpoint, LEADER_SYSID, signing=self.signing, geo=self.geo,
                            mav_type=mavlink.MAV_TYPE_HELICOPTER)
        self.formation = cfg.formation.to_params()
        self.position = np.array([float(position[0]), float(position[1]), 10.0])
        self.t0 = time.monotonic()
        self._next_pos = self._next_hb = 0.0
        self.sent = 0

    @staticmethod
    def _as_leader(cfg: Any) -> Any:
        signing = cfg.links.bus.signing.model_copy(update={"link_id": LEADER_SYSID})
        bus = cfg.links.bus.model_copy(update={"signing": signing})
        return cfg.model_copy(update={"links": cfg.links.model_copy(update={"bus": bus})})

    def _send(self, data: bytes) -> None:
        self.capture.append(data)
        if self.sending:
            self.sock.sendto(data, self.radio)
            self.sent += 1

    def now(self) -> float:
        return time.monotonic() - self.t0

    def step(self) -> None:
        now = self.now()
        if now >= self._next_pos:
            state = VehicleState(position=self.position.copy(), velocity=np.zeros(3),
                                 heading=0.0, valid=True)
            self.bus.broadcast_position(state, now)
            self._next_pos = now + 0.1
        if now >= self._next_hb:
            self.bus.broadcast_heartbeat(now)
            self.bus.broadcast_formation(now, self.position[:2], 0.0, self.formation, "rear",
                                         np.zeros(2))
            self._next_hb = now + 1.0

    def run(self, seconds: float, also: Any = None) -> None:
        """Keep broadcasting for ``seconds`` (``also()`` called every 10 ms)."""
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            self.step()
            if also is not None:
                also()
            time.sleep(0.01)

    def frames_at(self, position: tuple[float, float], count: int) -> list[bytes]:
        """``count`` genuinely signed position frames placing the leader at ``position``, made
        now but never sent: what an attacker could have captured from the air earlier."""
        saved, self.sending = self.sending, False
        start = len(self.capture)
        keep = self.position.copy()
        try:
            self.position = np.array([position[0], position[1], 10.0])
            for _ in range(count):
                state = VehicleState(position=self.position.copy(), velocity=np.zeros(3),
                                     heading=0.0, valid=True)
                self.bus.broadcast_position(state, self.now())
        finally:
            self.position = keep
            self.sending = saved
        return self.capture[start:]

    def close(self) -> None:
        self.sock.close()


def forged_frames(leader: Leader, position: tuple[float, float], count: int,
                  key: bytes | None) -> list[bytes]:
    """Frames claiming to be the leader (system id 1, component 191) at ``position``: unsigned
    when ``key`` is None, else signed with ``key`` (an attacker's wrong key). Alternates
    GLOBAL_POSITION_INT and FORMATION."""
    out: list[bytes] = []
    ep = MemoryEndpoint(deliver=out.append)
    signing = None
    if key is not None:
        signing = FleetSigning(key, LEADER_SYSID, time.time)
    bus = FieldBus(ep, LEADER_SYSID, signing=signing, geo=leader.geo,
                   mav_type=mavlink.MAV_TYPE_HELICOPTER)
    p = np.array([position[0], position[1], 10.0])
    for k in range(count):
        now = leader.now()
        if k % 2 == 0:
            bus.broadcast_position(VehicleState(position=p, velocity=np.zeros(3), heading=0.0,
                                                valid=True), now)
        else:
            bus.broadcast_formation(now, p[:2], 0.0, leader.formation, "rear", np.zeros(2))
    return out


def wrong_key() -> bytes:
    return passphrase_key("not-the-fleet-passphrase")


def udp_ports_of(pid: int) -> list[int]:
    """Local UDP ports (IPv4) of the sockets process ``pid`` holds open."""
    inodes = set()
    fd_dir = Path(f"/proc/{pid}/fd")
    for fd in fd_dir.iterdir():
        try:
            target = os.readlink(fd)
        except OSError:
            continue
        if target.startswith("socket:["):
            inodes.add(target[8:-1])
    ports = []
    for line in Path(f"/proc/{pid}/net/udp").read_text().splitlines()[1:]:
        cols = line.split()
        if len(cols) > 9 and cols[9] in inodes:
            ports.append(int(cols[1].split(":")[1], 16))
    return ports


def vehicle_link_port(member: Member) -> int:
    """The local port of a daemon's vehicle link (its one UDP socket besides the bus)."""
    assert member.daemon is not None
    others = [p for p in udp_ports_of(member.daemon.pid) if p != member.bus_port]
    assert len(others) == 1, others
    return others[0]


def rss_kib(pid: int) -> int:
    """Resident set size of ``pid`` (VmRSS, KiB)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise ValueError(f"no VmRSS for {pid}")


def counters_events(fleet: RealtimeFleet, member: Member) -> list[dict[str, Any]]:
    return fleet.daemon_events(member, "counters")


def latest_position(fleet: RealtimeFleet, sysid: int) -> np.ndarray | None:
    got = fleet.monitor.latest(sysid)
    return None if got is None else got[1][:2]


def positions_between(fleet: RealtimeFleet, sysid: int, t0: float, t1: float) -> np.ndarray:
    """(K, 2) positions the monitor received from ``sysid`` in monitor time ``[t0, t1]``."""
    with fleet.monitor.lock:
        log = fleet.monitor.positions.get(sysid)
        if log is None:
            return np.zeros((0, 2))
        pts = [p[:2] for t, p in zip(log.times, log.position, strict=True) if t0 <= t <= t1]
    return np.asarray(pts).reshape(-1, 2)


def wait_until(predicate: Any, timeout: float, leader: Leader | None = None) -> bool:
    """Poll ``predicate()`` for up to ``timeout`` s, keeping the leader broadcasting."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if predicate():
            return True
        if leader is not None:
            leader.step()
        time.sleep(0.01)
    return bool(predicate())
