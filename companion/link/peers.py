"""The latest state of every other vehicle on the field bus, with staleness and ordering.

Ordering is by the sender's ``time_boot_ms``: an update older than (or as old as) the one held is
out of order (UDP may reorder) and dropped. A sender that rebooted starts counting from zero again,
so an update is also taken when the sender's clock went back by more than ``reboot_jump`` seconds,
or when nothing from that sender was accepted for ``resync_after`` seconds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.state import PeerState


@dataclass(slots=True)
class PeerStats:
    accepted: int = 0
    out_of_order: int = 0
    own_ignored: int = 0
    reboots: int = 0


class Ordering:
    """Sender-time ordering per key (a sysid), shared by peer positions and formations."""

    def __init__(self, reboot_jump: float = 5.0, resync_after: float = 2.0) -> None:
        self.reboot_jump = reboot_jump
        self.resync_after = resync_after
        self._last: dict[int, tuple[float, float]] = {}

    def accept(self, key: int, sent_time: float, received_at: float) -> str | None:
        """``None`` to drop, ``"new"``, ``"newer"`` or ``"reboot"`` to take the update."""
        last = self._last.get(key)
        verdict: str | None
        if last is None:
            verdict = "new"
        else:
            last_sent, last_received = last
            if sent_time > last_sent:
                verdict = "newer"
            elif (
                last_sent - sent_time > self.reboot_jump
                or received_at - last_received > self.resync_after
            ):
                verdict = "reboot"
            else:
                verdict = None
        if verdict is not None:
            self._last[key] = (sent_time, received_at)
        return verdict

    def forget(self, key: int) -> None:
        self._last.pop(key, None)


class PeerTable:
    """Latest :class:`companion.state.PeerState` per system id; the own ``sysid`` is ignored."""

    def __init__(self, own_sysid: int, reboot_jump: float = 5.0, resync_after: float = 2.0) -> None:
        self.own_sysid = own_sysid
        self.stats = PeerStats()
        self._peers: dict[int, PeerState] = {}
        self._order = Ordering(reboot_jump, resync_after)
        self._accuracy: dict[int, float] = {}

    def __len__(self) -> int:
        return len(self._peers)

    def __contains__(self, sysid: object) -> bool:
        return sysid in self._peers

    def update(
        self,
        sysid: int,
        position: np.ndarray,
        velocity: np.ndarray,
        heading: float,
        sent_time: float,
        received_at: float,
    ) -> bool:
        """Record a broadcast; returns whether it was taken (False: own or out of order)."""
        if sysid == self.own_sysid:
            self.stats.own_ignored += 1
            return False
        verdict = self._order.accept(sysid, sent_time, received_at)
        if verdict is None:
            self.stats.out_of_order += 1
            return False
        if verdict == "reboot":
            self.stats.reboots += 1
        self.stats.accepted += 1
        self._peers[sysid] = PeerState(
            sysid=sysid,
            position=np.array(position, dtype=float),
            velocity=np.array(velocity, dtype=float),
            heading=float(heading),
            sent_time=float(sent_time),
            received_at=float(received_at),
            h_acc=self._accuracy.get(sysid, math.nan),
        )
        return True

    def set_accuracy(self, sysid: int, h_acc: float) -> None:
        """Record the horizontal accuracy ``h_acc`` (m, 1-sigma; NaN: unknown) that ``sysid``'s
        GPS reports (its GPS_RAW_INT on the bus); its state carries it from now on."""
        if sysid == self.own_sysid:
            return
        value = float(h_acc) if math.isfinite(h_acc) and h_acc > 0 else math.nan
        self._accuracy[sysid] = value
        peer = self._peers.get(sysid)
        if peer is not None:
            peer.h_acc = value

    def get(self, sysid: int) -> PeerState | None:
        return self._peers.get(sysid)

    def is_fresh(self, sysid: int, now: float, timeout: float) -> bool:
        peer = self._peers.get(sysid)
        return peer is not None and peer.age(now) <= timeout

    def fresh(self, now: float, timeout: float) -> list[PeerState]:
        """Peers heard from within ``timeout`` seconds of ``now``, by system id."""
        return [p for _, p in sorted(self._peers.items()) if p.age(now) <= timeout]

    def stale(self, now: float, timeout: float) -> list[int]:
        """System ids known but not heard from within ``timeout``."""
        return sorted(s for s, p in self._peers.items() if p.age(now) > timeout)

    def all(self) -> list[PeerState]:
        return [p for _, p in sorted(self._peers.items())]

    def forget(self, sysid: int) -> None:
        self._peers.pop(sysid, None)
        self._accuracy.pop(sysid, None)
        self._order.forget(sysid)
