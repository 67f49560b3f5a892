"""The hybridswarm dialect: regeneration is a no-op, FORMATION survives real links."""

from __future__ import annotations

import filecmp
import time

import pytest
from link_helpers import assert_formation_equal, formation_message

from companion.link.dialect import DIALECT_VERSION
from companion.link.dialect import hybridswarm as mavlink
from companion.link.dialect.generate import DIALECT_PY, DIALECT_XML, regenerate
from companion.link.transport import BusSocket, ConnectionEndpoint, MemoryLink


def test_regenerating_changes_nothing(tmp_path):
    generated = regenerate(tmp_path)
    assert generated.name == "hybridswarm.py"
    assert filecmp.cmp(generated, DIALECT_PY, shallow=False), (
        "companion/link/dialect/hybridswarm.py is stale: run python -m companion.link.dialect"
    )


def test_a_new_wire_form_bumps_the_dialect_version():
    """FORMATION's CRC extra (its fields, their types and names) is pinned to the version: a
    change of it without a new DIALECT_VERSION (and the XML's note of it) fails here."""
    wire_forms = {1: 58, 2: 234}
    assert mavlink.MAVLink_formation_message.crc_extra == wire_forms[DIALECT_VERSION]
    assert max(wire_forms) == DIALECT_VERSION
    assert f"): {DIALECT_VERSION}." in DIALECT_XML.read_text(encoding="utf-8")


def test_formation_velocity_is_named_for_its_enu_axes():
    """FORMATION's velocity is ENU (v_east, v_north); GLOBAL_POSITION_INT's is NED (vx north)."""
    names = mavlink.MAVLink_formation_message.fieldnames
    assert "v_east" in names and "v_north" in names
    assert "vx" not in names and "vy" not in names


def test_formation_id_needs_mavlink2_and_is_free_of_known_dialects():
    from pymavlink.dialects.v20 import all as every_dialect

    assert mavlink.MAVLINK_MSG_ID_FORMATION == 46000
    assert mavlink.MAVLINK_MSG_ID_FORMATION not in every_dialect.mavlink_map
    assert mavlink.WIRE_PROTOCOL_VERSION == "2.0"
    assert mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT in mavlink.mavlink_map


def test_formation_round_trip_in_memory():
    a, b = MemoryLink.pair(1, 191, 2, 191)
    sent = formation_message()
    a.send(sent)
    (got,) = b.poll()
    assert got.get_type() == "FORMATION"
    assert got.get_srcSystem() == 1 and got.get_srcComponent() == 191
    assert_formation_equal(got, sent)
    assert got.get_msgbuf()[0] == mavlink.PROTOCOL_MARKER_V2
    assert b.stats.received == 1 and b.stats.dropped() == 0


def _poll_until(endpoint, count, timeout=2.0):
    got = []
    deadline = time.monotonic() + timeout
    while len(got) < count and time.monotonic() < deadline:
        got.extend(endpoint.poll())
        time.sleep(0.002)
    return got


def test_formation_round_trip_over_udp_bus_sockets():
    rx = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191)
    tx = BusSocket(("127.0.0.1", 0), [rx.address], sysid=1, compid=191)
    try:
        sent = [formation_message(seq=i, time_boot_ms=1000 + i) for i in range(5)]
        for m in sent:
            tx.send(m)
        got = _poll_until(rx, 5)
        assert [m.seq for m in got] == list(range(5))
        for g, s in zip(got, sent, strict=True):
            assert_formation_equal(g, s)
        assert rx.last_sender == tx.address
    finally:
        tx.close()
        rx.close()


def test_formation_round_trip_over_mavutil_udp_connection_strings():
    server = ConnectionEndpoint("udpin:127.0.0.1:0", sysid=2, compid=191)
    port = server.conn.port.getsockname()[1]
    client = ConnectionEndpoint(f"udpout:127.0.0.1:{port}", sysid=1, compid=191)
    try:
        client.send(formation_message(seq=42))
        (got,) = _poll_until(server, 1)
        assert got.seq == 42
        server.send(formation_message(seq=43))
        (back,) = _poll_until(client, 1)
        assert back.seq == 43 and back.get_srcSystem() == 2
    finally:
        client.close()
        server.close()


def test_connection_endpoint_over_tcp():
    import socket

    listener = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    listener.bind(("127.0.0.1", 0))
    listener.listen(1)
    port = listener.getsockname()[1]
    client = ConnectionEndpoint(f"tcp:127.0.0.1:{port}", sysid=1, compid=191)
    peer, _ = listener.accept()
    peer.settimeout(2.0)
    try:
        msg = formation_message(seq=9)
        buf = msg.pack(mavlink.MAVLink(None, srcSystem=3, srcComponent=1))
        peer.sendall(buf[:20])
        assert client.poll() == []
        peer.sendall(buf[20:] + buf)
        got = _poll_until(client, 2)
        assert [m.seq for m in got] == [9, 9]
        assert client.stats.truncated == 0
        client.send(formation_message(seq=10))
        data = peer.recv(1024)
        parser = mavlink.MAVLink(None)
        assert parser.parse_buffer(data)[0].seq == 10
        peer.close()
        assert _poll_until(client, 1, timeout=0.3) == []
        assert not client.connected
    finally:
        client.close()
        listener.close()


def test_connection_endpoint_over_a_serial_pty():
    import os
    import select
    import tty

    pytest.importorskip("serial")
    master, slave = os.openpty()
    tty.setraw(slave)
    name = os.ttyname(slave)
    endpoint = ConnectionEndpoint(f"{name},57600", sysid=1, compid=191)
    try:
        buf = formation_message(seq=5).pack(mavlink.MAVLink(None, srcSystem=4, srcComponent=1))
        os.write(master, b"\x00\x01junk" + buf)
        got = _poll_until(endpoint, 1)
        assert [m.seq for m in got] == [5]
        assert endpoint.stats.garbage >= 1
        endpoint.send(formation_message(seq=6))
        deadline = time.monotonic() + 2.0
        data = b""
        parser = mavlink.MAVLink(None)
        parsed = None
        while parsed is None and time.monotonic() < deadline:
            readable, _, _ = select.select([master], [], [], 0.1)
            if readable:
                data += os.read(master, 1024)
                parsed = parser.parse_buffer(data)
        assert parsed is not None and parsed[0].seq == 6
    finally:
        endpoint.close()
        os.close(master)
        os.close(slave)
