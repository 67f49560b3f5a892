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
import struct
import time
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Callable, Iterable

from companion.link.mavlink import CompanionMAVLink, LinkStats, MAVLinkMessage
from companion.link.sources import SourceTally

#: largest frame MAVLink 2 allows: 10 header + 255 payload + 2 CRC + 13 signature
MAX_FRAME = 280
#: default limit of one field-bus datagram (several frames may share a datagram)
DEFAULT_MAX_DATAGRAM = 2048
#: default time one field-bus poll may spend reading and parsing (s): a fifth of a 20 Hz step
DEFAULT_POLL_BUDGET_S = 0.010
#: the field-bus socket's receive buffer asked for (bytes; the kernel caps it at
#: ``net.core.rmem_max``): room for a second of the fleet's traffic while a flood is read
RECEIVE_BUFFER_BYTES = 1 << 20
#: Linux's socket option for the count of datagrams the kernel dropped on a full buffer
SO_RXQ_OVFL = getattr(socket, "SO_RXQ_OVFL", 40)
_DROP_COUNT = struct.Struct("I")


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

    ``udpin:HOST:PORT`` (listen; replies go to the first sender), ``udpout:HOST:PORT``,
    ``udp:HOST:PORT`` (listen), ``tcp:HOST:PORT`` (client), or a serial device ``/dev/ttyX`` with
    ``baud`` (or ``/dev/ttyX,BAUD``) through pyserial. mavutil provides the byte transport; parsing
    and packing use this endpoint's :class:`CompanionMAVLink` (the project dialect).

    A poll reads until ``poll_budget_s`` has passed or ``max_reads`` reads were made (counted in
    ``saturated_polls`` when it stops so). On UDP the endpoint reads the socket itself: a
    datagram longer than ``max_datagram`` is counted as oversized and not parsed (mavutil reads
    64 KiB and parses it all), and only the autopilot's address is listened to: ``udpout``'s
    destination, or for ``udpin`` the first address heard, which is then the only one replies go
    to. The socket is connected to that address, so the kernel drops anyone else's datagrams (a
    foreign port's GLOBAL_POSITION_INT moved the vehicle's own position); any that were queued
    before are counted as ``foreign``.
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
        poll_budget_s: float = DEFAULT_POLL_BUDGET_S,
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
        self.poll_budget_s = float(poll_budget_s)
        self.connected = True
        self.autopilot: Address | None = None
        if self.datagram and not self.conn.udp_server:
            host, port = self.conn.destination_addr
            self._pin((socket.gethostbyname(host), int(port)))

    def _pin(self, autopilot: Address) -> None:
        """Listen to ``autopilot`` only: the socket is connected to it, so the kernel drops
        every other sender's datagrams before they are queued (a flood from elsewhere can
        neither cost a read nor crowd the autopilot's datagrams out of the buffer)."""
        self.autopilot = autopilot
        try:
            self.conn.port.connect(autopilot)
        except OSError:
            self.stats.receive_errors += 1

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
        clock = time.perf_counter
        deadline = clock() + self.poll_budget_s
        for _ in range(self.max_reads):
            try:
                data = self._read_datagram() if self.datagram else self.conn.recv(self.read_size)
            except (OSError, ValueError):
                self.stats.receive_errors += 1
                return out
            if data is None or not self.connected:
                return out
            if not data:
                if self.datagram:
                    continue
                return out
            if isinstance(data, str):
                data = data.encode("latin-1")
            out.extend(self.mav.feed(data, datagram=self.datagram))
            if clock() >= deadline:
                break
        self.stats.saturated_polls += 1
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
            self._pin(sender)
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

    The socket has SO_REUSEADDR (several daemons on one host may share a broadcast port),
    SO_BROADCAST and a receive buffer of :data:`RECEIVE_BUFFER_BYTES`. :meth:`poll` reads the
    pending datagrams until ``poll_budget_s`` of reading and parsing has passed (measured on a
    monotonic counter) or ``max_datagrams`` were read, so a flood cannot stall the caller's
    loop; a poll that stops so counts in ``saturated_polls`` and leaves the rest to the kernel's
    buffer. A datagram longer than ``max_datagram`` bytes is counted as oversized and not parsed.
    Datagrams the kernel dropped on a full buffer are counted in ``kernel_dropped`` (Linux's
    SO_RXQ_OVFL), and :attr:`sources` says who sent what.
    """

    def __init__(
        self,
        bind: Address | str,
        destinations: Iterable[Address | str],
        sysid: int,
        compid: int,
        max_datagram: int = DEFAULT_MAX_DATAGRAM,
        max_datagrams: int = 512,
        poll_budget_s: float = DEFAULT_POLL_BUDGET_S,
    ) -> None:
        super().__init__(sysid, compid)
        if max_datagram < MAX_FRAME:
            raise ValueError(f"max_datagram must be at least {MAX_FRAME}")
        if not poll_budget_s > 0:
            raise ValueError(f"poll_budget_s must be positive, got {poll_budget_s}")
        address = parse_address(bind) if isinstance(bind, str) else bind
        self.destinations: list[Address] = [
            parse_address(d) if isinstance(d, str) else (d[0], int(d[1])) for d in destinations
        ]
        self.max_datagram = max_datagram
        self.max_datagrams = max_datagrams
        self.poll_budget_s = float(poll_budget_s)
        self.sources = SourceTally()
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_BROADCAST, 1)
            self.sock.setblocking(False)
            self.sock.bind(address)
        except OSError:
            self.sock.close()
            raise
        for option, value in ((socket.SO_RCVBUF, RECEIVE_BUFFER_BYTES), (SO_RXQ_OVFL, 1)):
            try:
                self.sock.setsockopt(socket.SOL_SOCKET, option, value)
            except OSError:
                self.stats.receive_errors += 1
        self._ancillary = socket.CMSG_SPACE(_DROP_COUNT.size)
        self.last_sender: Address | None = None

    @property
    def address(self) -> Address:
        """The bound (host, port), with the port the kernel chose when bound to port 0."""
        host, port = self.sock.getsockname()[:2]
        return host, port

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
        stats = self.stats
        tally = self.sources
        limit = self.max_datagram + 1
        clock = time.perf_counter
        deadline = clock() + self.poll_budget_s
        for _ in range(self.max_datagrams):
            try:
                data, ancillary, _, sender = self.sock.recvmsg(limit, self._ancillary)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError as exc:
                if exc.errno in (errno.ECONNREFUSED, errno.EHOSTUNREACH, errno.ENETUNREACH):
                    continue
                stats.receive_errors += 1
                return out
            for level, kind, value in ancillary:
                if level == socket.SOL_SOCKET and kind == SO_RXQ_OVFL \
                        and len(value) >= _DROP_COUNT.size:
                    stats.kernel_dropped = max(stats.kernel_dropped,
                                               _DROP_COUNT.unpack_from(value)[0])
            sender = sender[:2]
            self.last_sender = sender
            if len(data) > self.max_datagram:
                stats.oversized += 1
                tally.add(sender, 0, 1)
            elif not data:
                stats.truncated += 1
                tally.add(sender, 0, 1)
            else:
                delivered = len(out)
                dropped = stats.dropped()
                out.extend(self.mav.feed(data, datagram=True))
                tally.add(sender, len(out) - delivered, stats.dropped() - dropped)
            if clock() >= deadline:
                break
        stats.saturated_polls += 1
        return out

    def close(self) -> None:
        if not self.closed:
            super().close()
            self.sock.close()
