"""The vehicle link's transport comes back (companion.link.transport.ConnectionEndpoint): a serial
port that vanished (a pty whose other side closed, as a USB autopilot rebooting) and a TCP
connection are reopened, a listening UDP link lets go of a silent autopilot and pins the one that
comes back from another address (never a flood of garbage or another system), a ``udpout`` link
rides out refusals. Nothing pymavlink would print reaches stdout. Real ptys and sockets."""

from __future__ import annotations

import os
import select
import socket
import time
import tty
from pathlib import Path

import pytest
from link_helpers import heartbeat_frame, poll_for

from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import ConnectionEndpoint

pytestmark = pytest.mark.realtime  # reopen attempts timed on the wall clock

pytest.importorskip("serial")

AUTOPILOT = 2


def _frame(msg, sysid: int = AUTOPILOT) -> bytes:
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)))


def _heartbeat(sysid: int = AUTOPILOT) -> bytes:
    return heartbeat_frame(sysid)


def _poll(ep: ConnectionEndpoint, seconds: float = 0.2) -> list:
    return poll_for(ep, seconds)


def _companion_heartbeat():
    return mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)


class Port:
    """A serial device at a fixed path that can vanish and come back: a pty behind a symlink
    (as udev's /dev/serial/by-id names)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.master: int | None = None
        self.slave: int | None = None
        self.plug()

    def plug(self) -> None:
        self.master, self.slave = os.openpty()
        tty.setraw(self.slave)
        os.symlink(os.ttyname(self.slave), self.path)

    def unplug(self) -> None:
        os.remove(self.path)
        for fd in (self.master, self.slave):
            if fd is not None:
                os.close(fd)
        self.master = self.slave = None

    def read(self, timeout: float = 1.0) -> bytes:
        assert self.master is not None
        data = b""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if select.select([self.master], [], [], 0.05)[0]:
                data += os.read(self.master, 4096)
                if data:
                    return data
        return data


def test_a_serial_port_that_vanishes_fails_quietly_and_is_reopened_when_back(
        tmp_path: Path, capfd: pytest.CaptureFixture[str]) -> None:
    port = Port(tmp_path / "ttyAUTOPILOT")
    ep = ConnectionEndpoint(f"{port.path},57600", 255, 190)
    try:
        assert port.master is not None
        os.write(port.master, _heartbeat())
        assert [m.get_type() for m in _poll(ep)] == ["HEARTBEAT"]
        os.write(port.master, _heartbeat()[:6])       # half a frame, then the port goes
        time.sleep(0.05)
        port.unplug()
        assert _poll(ep) == []
        assert ep.failure is not None and "read failed" in ep.failure and not ep.connected
        ep.send(_companion_heartbeat())
        assert ep.stats.send_errors == 1
        started = time.perf_counter()
        with pytest.raises(OSError, match="No such file"):
            ep.reopen()
        assert time.perf_counter() - started < 0.1      # an attempt costs the loop nothing
        assert ep.failure is not None and _poll(ep, 0.05) == []
        port.plug()
        ep.reopen()
        assert ep.failure is None and ep.connected
        os.write(port.master, _heartbeat())
        got = _poll(ep)
        assert [m.get_type() for m in got] == ["HEARTBEAT"]  # the stale half frame is gone
        ep.send(_companion_heartbeat())
        parsed = mavlink.MAVLink(None).parse_buffer(port.read())
        assert parsed and parsed[0].get_srcSystem() == 255
    finally:
        ep.close()
        if port.master is not None:
            port.unplug()
    out, err = capfd.readouterr()
    assert out == "" and err == "", (out, err)


def test_a_write_error_alone_marks_a_serial_link_failed(tmp_path: Path,
                                                        capfd: pytest.CaptureFixture[str]) -> None:
    """pymavlink's own write prints "Device ... is dead" and hides the error; the endpoint's
    does neither."""
    port = Port(tmp_path / "ttyAUTOPILOT")
    ep = ConnectionEndpoint(str(port.path), 255, 190)
    try:
        port.unplug()
        ep.send(_companion_heartbeat())
        assert ep.failure is not None and ep.failure.startswith("write failed")
    finally:
        ep.close()
    assert capfd.readouterr() == ("", "")


def _free_port() -> int:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port



def test_udpin_repins_only_when_told_and_only_to_its_autopilot(sockets) -> None:
    port = _free_port()
    ep = ConnectionEndpoint(f"udpin:127.0.0.1:{port}", 255, 190, autopilot_sysid=AUTOPILOT)
    first, flooder, other_system, second = sockets(), sockets(), sockets(), sockets()
    here = ("127.0.0.1", port)
    try:
        assert ep.listening and ep.autopilot is None
        flooder.sendto(b"\x00garbage" * 40, here)
        other_system.sendto(_heartbeat(sysid=9), here)
        first.sendto(_heartbeat(), here)
        time.sleep(0.05)
        assert [m.get_srcSystem() for m in _poll(ep)] == [AUTOPILOT]
        assert ep.autopilot == first.getsockname()
        assert ep.stats.foreign == 1 and ep.stats.received == 1 and ep.stats.garbage >= 1
        # pinned: nobody else is heard, however valid
        second.sendto(_heartbeat(), here)
        assert _poll(ep) == []
        # told the autopilot went silent, the link listens again and the first valid sender of
        # the autopilot's system wins; the garbage flooder never does
        assert ep.release_pin() == first.getsockname()
        assert ep.autopilot is None and ep.failure is None and ep.connected
        for _ in range(20):
            flooder.sendto(b"\xfd\xff" * 100, here)
        second.sendto(_heartbeat(), here)
        time.sleep(0.05)
        assert [m.get_srcSystem() for m in _poll(ep)] == [AUTOPILOT]
        assert ep.autopilot == second.getsockname()
        ep.send(_companion_heartbeat())
        assert second.recvfrom(1024)[0][:1] == b"\xfd"
        first.sendto(_heartbeat(), here)                    # the old address is foreign now
        assert _poll(ep) == []
        assert ep.release_pin() is not None and ep.release_pin() is None
    finally:
        ep.close()


def test_udpout_rides_out_refusals_while_its_autopilot_is_down() -> None:
    port = _free_port()
    ep = ConnectionEndpoint(f"udpout:127.0.0.1:{port}", 255, 190)
    autopilot = None
    try:
        for _ in range(10):                 # nobody there: ICMP port unreachable each time
            ep.send(_companion_heartbeat())
            assert ep.poll() == []
            time.sleep(0.01)
        assert ep.failure is None and ep.connected and not ep.listening
        autopilot = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        autopilot.bind(("127.0.0.1", port))
        autopilot.settimeout(1.0)
        ep.send(_companion_heartbeat())
        _, companion = autopilot.recvfrom(1024)
        autopilot.sendto(_heartbeat(), companion)
        assert [m.get_type() for m in _poll(ep)] == ["HEARTBEAT"]
    finally:
        ep.close()
        if autopilot is not None:
            autopilot.close()


def test_tcp_is_reopened_once_the_autopilot_listens_again() -> None:
    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    ep = ConnectionEndpoint(f"tcp:127.0.0.1:{port}", 255, 190)
    try:
        peer, _ = listener.accept()
        peer.close()
        listener.close()
        assert _poll(ep) == [] and ep.failure is not None
        started = time.perf_counter()
        with pytest.raises(OSError):
            ep.reopen()
        assert time.perf_counter() - started < 0.6
        listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        listener.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        listener.bind(("127.0.0.1", port))
        listener.listen(1)
        ep.reopen()
        peer, _ = listener.accept()
        peer.sendall(_heartbeat())
        assert [m.get_type() for m in _poll(ep)] == ["HEARTBEAT"]
        peer.close()
    finally:
        ep.close()
        listener.close()
