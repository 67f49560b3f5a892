"""MAVLink endpoints: pymavlink connection strings, in-memory pairs, and the field-bus UDP socket.

Every endpoint has the same small surface (:class:`MavEndpoint`):

    endpoint.mav        CompanionMAVLink (srcSystem / srcComponent / signing)
    endpoint.send(msg)  pack with ``mav`` and write (errors are counted, never raised)
    endpoint.poll()     every complete valid message received since the last poll; non-blocking;
                        malformed, truncated, oversized, unknown, unsigned, wrongly signed and
                        replayed input is counted in ``endpoint.stats`` and dropped, never raised
    endpoint.close()

All of them carry real MAVLink 2 bytes of the ``hybridswarm`` dialect.
"""

from __future__ import annotations

import errno
import socket
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable, Sequence

from companion.link.mavlink import CompanionMAVLink, LinkStats, MAVLinkMessage

#: largest frame MAVLink 2 allows: 10 header + 255 payload + 2 CRC + 13 signature
MAX_FRAME = 280
#: default limit of one field-bus datagram (several frames may share a datagram)
DEFAULT_MAX_DATAGRAM = 2048


class MavEndpoint(ABC):
    """A MAVLink connection: ``send``, non-blocking ``poll``, ``close``, ``mav`` and ``stats``."""

    #: each inbound chunk is a datagram (a partial frame at its end is truncated, not kept)
    datagram: bool = True

    def __init__(self, sysid: int, compid: int) -> None:
        self.mav = CompanionMAVLink(self, srcSystem=sysid, srcComponent=compid)
        self.closed = False

    @property
    def stats(self) -> LinkStats:
        return self.mav.stats

    def send(self, msg: MAVLinkMessage) -> None:
        if self.closed:
            self.stats.send_errors += 1
            return
        self.mav.send(msg)

    @abstractmethod
    def write(self, buf: bytes | bytearray) -> None:
        """Transport write of one packed frame (called by ``mav.send``)."""

    @abstractmethod
    def poll(self) -> list[MAVLinkMessage]: ...

    def close(self) -> None:
        self.closed = True

    def __enter__(self) -> MavEndpoint:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class MemoryEndpoint(MavEndpoint):
    """One side of an in-memory link (the lockstep world): frames go to ``deliver``.

    ``deliver`` receives the bytes of each frame sent (the peer's :meth:`inject` for a plain pair;
    a simulated radio may sit in between). :meth:`inject` queues inbound bytes, parsed on the next
    :meth:`poll` by this side's own parser. The inbound queue is bounded (``max_queue`` chunks);
    chunks beyond it are counted as overflow. ``pull``, when set, is called at the start of every
    poll: a peer that gathers its frames into datagrams hands over the ones it has pending.
    """

    def __init__(
        self,
        sysid: int = 0,
        compid: int = 0,
        deliver: Callable[[bytes], None] | None = None,
        max_queue: int = 4096,
    ) -> None:
        super().__init__(sysid, compid)
        self.deliver = deliver
        self.pull: Callable[[], None] | None = None
        self._inbox: deque[bytes] = deque()
        self.max_queue = max_queue

    def write(self, buf: bytes | bytearray) -> None:
        if self.deliver is not None:
            self.deliver(bytes(buf))

    def inject(self, data: bytes | bytearray) -> None:
        if self.closed:
            return
        if len(self._inbox) >= self.max_queue:
            self.stats.overflow += 1
            return
        self._inbox.append(bytes(data))

    def pending(self) -> int:
        return len(self._inbox)

    def discard(self) -> int:
        """Drop what was delivered and not yet polled, unparsed (a listener that does not read
        its input, as a replayed companion); returns how many chunks went."""
        if self.pull is not None:
            self.pull()
        n = len(self._inbox)
        self._inbox.clear()
        return n

    def poll(self) -> list[MAVLinkMessage]:
        if self.pull is not None:
            self.pull()
        out: list[MAVLinkMessage] = []
        while self._inbox:
            out.extend(self.mav.feed(self._inbox.popleft(), datagram=self.datagram))
        return out


class MemoryLink:
    """Factory of connected :class:`MemoryEndpoint` pairs."""

    @staticmethod
    def pair(
        sysid_a: int = 0, compid_a: int = 0, sysid_b: int = 0, compid_b: int = 0
    ) -> tuple[MemoryEndpoint, MemoryEndpoint]:
        a = MemoryEndpoint(sysid_a, compid_a)
        b = MemoryEndpoint(sysid_b, compid_b)
        a.deliver = b.inject
        b.deliver = a.inject
        return a, b


class ConnectionEndpoint(MavEndpoint):
    """An endpoint from a pymavlink connection string, opened with ``mavutil``.

    ``udpin:HOST:PORT`` (listen; replies go to whoever sent), ``udpout:HOST:PORT``,
    ``udp:HOST:PORT`` (listen), ``tcp:HOST:PORT`` (client), or a serial device ``/dev/ttyX`` with
    ``baud`` (or ``/dev/ttyX,BAUD``) through pyserial. mavutil provides the byte transport; parsing
    and packing use this endpoint's :class:`CompanionMAVLink` (the project dialect).

    On UDP the endpoint reads the socket itself: a datagram longer than ``max_datagram`` is
    counted as oversized and not parsed (mavutil reads 64 KiB and parses it all), and only the
    autopilot's address is listened to: ``udpout``'s destination, or for ``udpin`` the first
    address heard, which is then the only one replies go to. Datagrams from anyone else are
    counted as ``foreign`` and dropped (a foreign port's GLOBAL_POSITION_INT moved the
    vehicle's own position).
    """

    def __init__(
        self,
        connection: str,
        sysid: int,
        compid: int,
        baud: int = 115200,
        max_reads: int = 256,
        read_size: int = 4096,
        max_datagram: int = DEFAULT_MAX_DATAGRAM,
    ) -> None:
        from pymavlink import mavutil

        super().__init__(sysid, compid)
        self.connection = connection
        self.conn = mavutil.mavlink_connection(
            connection, baud=baud, source_system=sysid, source_component=compid
        )
        self.conn.mav = self.mav
        self.conn.handle_eof = self._on_eof
        self.conn.handle_disconnect = self._on_eof
        self.datagram = isinstance(self.conn, mavutil.mavudp)
        self.max_reads = max_reads
        self.read_size = read_size
        self.max_datagram = max_datagram
        self.connected = True
        self.autopilot: Address | None = None
        if self.datagram and not self.conn.udp_server:
            host, port = self.conn.destination_addr
            self.autopilot = (socket.gethostbyname(host), int(port))

    def _on_eof(self) -> None:
        self.connected = False

    def write(self, buf: bytes | bytearray) -> None:
        if not self.connected:
            self.stats.send_errors += 1
            return
        try:
            self.conn.write(bytes(buf))
        except (OSError, ValueError):
            self.stats.send_errors += 1

    def poll(self) -> list[MAVLinkMessage]:
        out: list[MAVLinkMessage] = []
        if self.closed or not self.connected:
            return out
        for _ in range(self.max_reads):
            try:
                data = self._read_datagram() if self.datagram else self.conn.recv(self.read_size)
            except (OSError, ValueError):
                self.stats.receive_errors += 1
                break
            if data is None or not self.connected:
                break
            if not data:
                if self.datagram:
                    continue
                break
            if isinstance(data, str):
                data = data.encode("latin-1")
            out.extend(self.mav.feed(data, datagram=self.datagram))
        return out

    def _read_datagram(self) -> bytes | None:
        """One datagram from the autopilot; ``b""`` for one dropped (oversized, foreign, empty),
        None when none is pending."""
        conn = self.conn
        try:
            data, sender = conn.port.recvfrom(self.max_datagram + 1)
        except (BlockingIOError, InterruptedError):
            return None
        except OSError as exc:
            if exc.errno in (errno.ECONNREFUSED, errno.EHOSTUNREACH, errno.ENETUNREACH):
                return b""
            raise
        sender = (sender[0], int(sender[1]))
        if self.autopilot is None:
            self.autopilot = sender
            conn.clients = {sender}
            conn.clients_last_alive = {sender: time.time()}
        elif sender != self.autopilot:
            self.stats.foreign += 1
            return b""
        elif conn.udp_server:
            conn.clients_last_alive[sender] = time.time()
        if len(data) > self.max_datagram:
            self.stats.oversized += 1
            return b""
        if not data:
            self.stats.truncated += 1
        return data

    def close(self) -> None:
        if not self.closed:
            super().close()
            try:
                self.conn.close()
            except OSError:
                self.stats.receive_errors += 1


Address = tuple[str, int]


def parse_address(text: str) -> Address:
    """``"host:port"`` -> ``(host, port)``."""
    host, sep, port = text.rpartition(":")
    if not sep or not host:
        raise ValueError(f"expected HOST:PORT, got {text!r}")
    value = int(port)
    if not 0 <= value <= 65535:
        raise ValueError(f"port out of range in {text!r}")
    return host, value


class BusSocket(MavEndpoint):
    """The field bus: one UDP socket, bound to ``bind``, sending each frame as one datagram to
    every address in ``destinations`` (broadcast addresses on the field LAN, or the simulated
    radio's address in SITL).

    The socket has SO_REUSEADDR (several daemons on one host may share a broadcast port) and
    SO_BROADCAST. :meth:`poll` reads every pending datagram (at most ``max_datagrams`` per call, so
    a flood cannot stall the caller's loop); a datagram longer than ``max_datagram`` bytes is
    counted as oversized and not parsed.
    """

    def __init__(
        self,
        bind: Address | str,
        destinations: Iterable[Address | str],
        sysid: int,
        compid: int,
        max_datagram: int = DEFAULT_MAX_DATAGRAM,
        max_datagrams: int = 512,
    ) -> None:
        super().__init__(sysid, compid)
        if max_datagram < MAX_FRAME:
            raise ValueError(f"max_datagram must be at least {MAX_FRAME}")
        address = parse_address(bind) if isinstance(bind, str) else bind
        self.destinations: list[Address] = [
            parse_address(d) if isinstance(d, str) else (d[0], int(d[1])) for d in destinations
        ]
        self.max_datagram = max_datagram
        self.max_datagrams = max_datagrams
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            self.sock.setblocking(False)
            self.sock.bind(address)
        except OSError:
            self.sock.close()
            raise
        self.last_sender: Address | None = None

    @property
    def address(self) -> Address:
        """The bound (host, port), with the port the kernel chose when bound to port 0."""
        host, port = self.sock.getsockname()[:2]
        return host, port

    def set_destinations(self, destinations: Sequence[Address]) -> None:
        self.destinations = [(h, int(p)) for h, p in destinations]

    def write(self, buf: bytes | bytearray) -> None:
        data = bytes(buf)
        for dest in self.destinations:
            try:
                self.sock.sendto(data, dest)
            except OSError:
                self.stats.send_errors += 1

    def poll(self) -> list[MAVLinkMessage]:
        out: list[MAVLinkMessage] = []
        if self.closed:
            return out
        limit = self.max_datagram + 1
        for _ in range(self.max_datagrams):
            try:
                data, sender = self.sock.recvfrom(limit)
            except (BlockingIOError, InterruptedError):
                break
            except OSError as exc:
                if exc.errno in (errno.ECONNREFUSED, errno.EHOSTUNREACH, errno.ENETUNREACH):
                    continue
                self.stats.receive_errors += 1
                break
            self.last_sender = sender[:2]
            if len(data) > self.max_datagram:
                self.stats.oversized += 1
                continue
            if not data:
                self.stats.truncated += 1
                continue
            out.extend(self.mav.feed(data, datagram=True))
        return out

    def close(self) -> None:
        if not self.closed:
            super().close()
            self.sock.close()
