"""Garbage in: random, truncated, oversized and mutated datagrams are counted and dropped."""

from __future__ import annotations

import time

import numpy as np
from link_helpers import formation_message

from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import BusSocket, MemoryEndpoint


def packed(seq=0, sysid=1):
    return bytes(formation_message(seq=seq).pack(mavlink.MAVLink(None, sysid, 191)))


def test_each_kind_of_garbage_counted():
    ep = MemoryEndpoint(2, 191)
    good = packed()
    bad_crc = bytearray(good)
    bad_crc[-1] ^= 0xFF
    unknown = bytearray(good)
    unknown[7:10] = (12345).to_bytes(3, "little")
    ep.inject(b"\x01\x02\x03 hello")
    ep.inject(good[:30])
    ep.inject(bytes(bad_crc))
    ep.inject(bytes(unknown))
    ep.inject(b"\xfd")
    ep.inject(b"")
    ep.inject(b"noise" + good)
    assert [m.seq for m in ep.poll()] == [0]
    s = ep.stats
    assert s.garbage == 2 and s.truncated == 2 and s.malformed == 1 and s.unknown == 1
    assert s.received == 1


def test_a_truncated_datagram_does_not_eat_the_next():
    ep = MemoryEndpoint(2, 191)
    good = packed(seq=3)
    ep.inject(good[:-5])
    ep.inject(good)
    assert [m.seq for m in ep.poll()] == [3]
    assert ep.stats.truncated == 1


def test_several_frames_in_one_datagram():
    ep = MemoryEndpoint(2, 191)
    ep.inject(packed(1) + packed(2) + packed(3))
    assert [m.seq for m in ep.poll()] == [1, 2, 3]


def test_random_and_mutated_input_never_raises():
    rng = np.random.default_rng(7)
    ep = MemoryEndpoint(2, 191, max_queue=100_000)
    good = packed()
    for i in range(6000):
        kind = i % 3
        if kind == 0:
            data = rng.integers(0, 256, rng.integers(0, 400)).astype(np.uint8).tobytes()
        elif kind == 1:
            data = bytearray(good)
            for _ in range(rng.integers(1, 4)):
                data[rng.integers(0, len(data))] = rng.integers(0, 256)
            data = bytes(data)
        else:
            data = bytes([0xFD]) + rng.integers(0, 256, rng.integers(0, 300)).astype(
                np.uint8).tobytes()
        ep.inject(data)
        if i % 500 == 0:
            ep.inject(good)
    got = ep.poll()
    assert sum(1 for m in got if m.get_type() == "FORMATION" and m.seq == 0) >= 12
    assert ep.mav.buf_len() == 0
    assert ep.stats.dropped() > 5000


def test_memory_queue_is_bounded():
    ep = MemoryEndpoint(max_queue=10)
    for _ in range(25):
        ep.inject(packed())
    assert ep.pending() == 10 and ep.stats.overflow == 15
    assert len(ep.poll()) == 10


def test_bus_socket_drops_oversized_and_garbage_datagrams():
    import socket

    rx = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191, max_datagram=600)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        good = packed(seq=11)
        tx.sendto(b"\x00" * 5000, rx.address)
        tx.sendto(good * 3, rx.address)
        tx.sendto(good[:17], rx.address)
        tx.sendto(b"garbage!", rx.address)
        tx.sendto(b"", rx.address)
        tx.sendto(good, rx.address)
        got = []
        deadline = time.monotonic() + 2.0
        while time.monotonic() < deadline and rx.stats.received < 4:
            got.extend(rx.poll())
            time.sleep(0.002)
        assert [m.seq for m in got] == [11, 11, 11, 11]
        s = rx.stats
        assert s.oversized == 1 and s.truncated == 2 and s.garbage == 1
    finally:
        tx.close()
        rx.close()


def test_bus_socket_poll_is_bounded_per_call():
    import socket

    rx = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191, max_datagrams=50)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for _ in range(120):
            tx.sendto(packed(), rx.address)
        time.sleep(0.05)
        assert len(rx.poll()) == 50
        assert len(rx.poll()) == 50
        assert len(rx.poll()) == 20
        assert rx.poll() == []
    finally:
        tx.close()
        rx.close()


def test_bus_socket_sends_to_every_destination_and_survives_unreachable():
    a = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191)
    b = BusSocket(("127.0.0.1", 0), [], sysid=3, compid=191)
    tx = BusSocket(("127.0.0.1", 0), [a.address, b.address, ("127.0.0.1", 9)], sysid=1,
                   compid=191)
    try:
        for i in range(3):
            tx.send(formation_message(seq=i))
            tx.poll()
        deadline = time.monotonic() + 2.0
        got_a, got_b = [], []
        while time.monotonic() < deadline and (len(got_a) < 3 or len(got_b) < 3):
            got_a.extend(a.poll())
            got_b.extend(b.poll())
            time.sleep(0.002)
        assert [m.seq for m in got_a] == [m.seq for m in got_b] == [0, 1, 2]
    finally:
        for s in (a, b, tx):
            s.close()
    assert tx.poll() == []
    tx.send(formation_message())
    assert tx.stats.send_errors == 1
