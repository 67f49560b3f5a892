"""Byte endpoints the autopilot emulation talks through.

The autopilot never owns a socket: it is handed an endpoint with ``send_bytes(data)`` and
``recv_bytes() -> list[bytes]``. The lockstep world uses :func:`memory_pair` (two in-memory
queues carrying real MAVLink bytes, one datagram per call); the real-time shell wraps a pymavlink
connection string (``udpin:``, ``udpout:``, ``tcp:``, serial) in :class:`MavConnectionEndpoint`.
"""

from __future__ import annotations

from collections import deque
from typing import Protocol


class ByteEndpoint(Protocol):
    """A byte pipe: what the autopilot is given.

    An optional ``datagram`` attribute (default True) says each received chunk is a whole
    datagram, so a frame left incomplete at its end is dropped rather than continued.
    """

    def send_bytes(self, data: bytes) -> None:
        """Queue ``data`` (one or more whole MAVLink frames) for the other side."""

    def recv_bytes(self) -> list[bytes]:
        """Everything that arrived since the last call, oldest first; never blocks."""


class MemoryEndpoint:
    """One end of an in-memory pipe; see :func:`memory_pair`.

    ``max_queue`` bounds the undelivered backlog; the oldest chunks are dropped past it (and
    counted in ``overflow``), as a full serial buffer would.
    """

    datagram = True

    def __init__(self, max_queue: int = 10_000) -> None:
        self._inbox: deque[bytes] = deque()
        self._peer: MemoryEndpoint | None = None
        self.max_queue = max_queue
        self.overflow = 0
        self.bytes_sent = 0
        self.closed = False

    def send_bytes(self, data: bytes) -> None:
        """Append ``data`` to the peer's inbox (dropped if either side is closed)."""
        peer = self._peer
        if self.closed or peer is None or peer.closed or not data:
            return
        if len(peer._inbox) >= peer.max_queue:
            peer._inbox.popleft()
            peer.overflow += 1
        peer._inbox.append(bytes(data))
        self.bytes_sent += len(data)

    def recv_bytes(self) -> list[bytes]:
        """Drain this end's inbox."""
        out = list(self._inbox)
        self._inbox.clear()
        return out

    def pending(self) -> int:
        """Chunks waiting in this end's inbox."""
        return len(self._inbox)

    def close(self) -> None:
        """Stop sending and receiving on this end."""
        self.closed = True
        self._inbox.clear()


def memory_pair(max_queue: int = 10_000) -> tuple[MemoryEndpoint, MemoryEndpoint]:
    """Two connected in-memory endpoints: bytes sent on one are received on the other."""
    a = MemoryEndpoint(max_queue)
    b = MemoryEndpoint(max_queue)
    a._peer = b
    b._peer = a
    return a, b


class MavConnectionEndpoint:
    """A pymavlink connection string (``mavutil.mavlink_connection``) as a byte endpoint.

    ``udpin:HOST:PORT`` listens and answers every client heard from; ``udpout:HOST:PORT`` sends
    to a ground station (as ArduPilot SITL does to 14550) and hears its replies; ``tcp:`` and
    serial devices work too. Socket errors are counted in ``errors``, never raised.
    """

    def __init__(self, url: str, source_system: int = 1, source_component: int = 1,
                 baud: int = 115200) -> None:
        from pymavlink import mavutil

        self.url = url
        # Datagram links (UDP) deliver whole frames per read; streams (serial, TCP) may split.
        self.datagram = url.startswith(("udp", "udpin", "udpout", "udpbcast"))
        self.conn = mavutil.mavlink_connection(url, baud=baud, source_system=source_system,
                                               source_component=source_component,
                                               autoreconnect=True)
        self.errors = 0

    def send_bytes(self, data: bytes) -> None:
        """Write ``data`` to the connection."""
        try:
            self.conn.write(data)
        except OSError:
            self.errors += 1

    def recv_bytes(self, max_chunks: int = 256) -> list[bytes]:
        """Read whatever is waiting (non-blocking), up to ``max_chunks`` reads."""
        out: list[bytes] = []
        for _ in range(max_chunks):
            try:
                data = self.conn.recv(4096)
            except OSError:
                self.errors += 1
                break
            if not data:
                break
            out.append(data.encode("latin-1") if isinstance(data, str) else bytes(data))
        return out

    def fileno(self) -> int | None:
        """The underlying descriptor (for select), if any."""
        try:
            return int(self.conn.fd)
        except (AttributeError, TypeError, ValueError):
            return None

    def close(self) -> None:
        """Close the connection."""
        try:
            self.conn.close()
        except OSError:
            self.errors += 1
