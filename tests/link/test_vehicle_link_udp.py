"""The vehicle link over UDP (companion.link.transport.ConnectionEndpoint): only the autopilot's
address is listened to (the socket is connected to it, so the kernel drops other senders'
datagrams; any queued before the pin are counted as foreign), and an oversized datagram is not
parsed (issue 17, item 3). Real sockets on loopback."""

from __future__ import annotations

import socket
import time

import pytest
from link_helpers import heartbeat_frame, poll_for

from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import ConnectionEndpoint


def _frame(sysid: int, msg) -> bytes:
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)))


def _heartbeat(sysid: int = 1) -> bytes:
    return heartbeat_frame(sysid)


def _position(sysid: int = 1, lat: int = 473977420) -> bytes:
    return _frame(sysid, mavlink.MAVLink_global_position_int_message(
        0, lat, 85455940, 488000, 0, 0, 0, 0, 0))


def _poll(ep: ConnectionEndpoint, seconds: float = 0.3) -> list:
    return poll_for(ep, seconds)



def test_udpout_listens_to_its_autopilot_only_and_drops_oversized(sockets) -> None:
    autopilot, stranger = sockets(), sockets()
    port = autopilot.getsockname()[1]
    ep = ConnectionEndpoint(f"udpout:127.0.0.1:{port}", 255, 190)
    try:
        ep.write(_heartbeat(255))                    # gives the endpoint its local port
        local = autopilot.recvfrom(1024)[1]
        autopilot.sendto(_heartbeat(), local)
        stranger.sendto(_position(lat=0), local)     # a foreign GLOBAL_POSITION_INT
        autopilot.sendto(_heartbeat() * 120, local)  # 2.5 KB: over the 2048 B limit
        autopilot.sendto(_position(), local)
        got = _poll(ep)
        assert [m.get_type() for m in got] == ["HEARTBEAT", "GLOBAL_POSITION_INT"]
        assert got[1].lat == 473977420
        # the stranger's datagram never reached the socket (connected to the autopilot)
        assert ep.stats.foreign == 0 and ep.stats.oversized == 1
    finally:
        ep.close()


def test_udpin_pins_the_first_sender_and_replies_to_it_alone(sockets) -> None:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    ep = ConnectionEndpoint(f"udpin:127.0.0.1:{port}", 255, 190)
    autopilot, stranger = sockets(), sockets()
    try:
        autopilot.sendto(_heartbeat(), ("127.0.0.1", port))
        stranger.sendto(_heartbeat(7), ("127.0.0.1", port))   # queued before the pin
        time.sleep(0.05)
        assert [m.get_type() for m in _poll(ep)] == ["HEARTBEAT"]
        assert ep.stats.foreign == 1
        stranger.sendto(_heartbeat(7), ("127.0.0.1", port))   # dropped by the kernel
        assert _poll(ep) == [] and ep.stats.foreign == 1
        ep.write(_heartbeat(255))
        autopilot.settimeout(1.0)
        assert autopilot.recvfrom(1024)[0] == _heartbeat(255)
        stranger.setblocking(False)
        with pytest.raises(BlockingIOError):
            stranger.recvfrom(1024)
    finally:
        ep.close()


def test_udpbcast_pins_the_first_autopilot_that_answers_not_the_broadcast_address(sockets):
    """``udpbcast:`` sends to a broadcast address until an autopilot answers: the link must not
    be connected to the broadcast address (the kernel would drop the unicast answer); it pins
    the first sender of a valid frame and sends to it from then on."""
    autopilot = sockets()
    ep = ConnectionEndpoint("udpbcast:127.255.255.255:9", 255, 190)
    try:
        assert ep.autopilot is None
        ep.conn.port.bind(("127.0.0.1", 0))
        local = ep.conn.port.getsockname()
        autopilot.sendto(_heartbeat(), local)
        assert [m.get_type() for m in _poll(ep)] == ["HEARTBEAT"]
        assert ep.autopilot == autopilot.getsockname()
        ep.write(_heartbeat(255))
        autopilot.settimeout(1.0)
        assert autopilot.recvfrom(1024)[0] == _heartbeat(255)
    finally:
        ep.close()
