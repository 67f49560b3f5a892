"""The field bus's datagram rule (issue 17, item 2): whole frames only, at most one frame of a
datagram through pymavlink's byte parser, and the rest after a rejected frame not parsed.

A datagram of 2 KB made of short MAVLink 1 headers cost about 3.4 ms in pymavlink's parser; the
rule bounds the parser's work per datagram by one frame (at most 280 bytes), which these tests
check by counting the bytes handed to ``parse_char`` (no timing here; the cost is in
benchmarks/fieldbus.py).
"""

from __future__ import annotations

import struct

import pytest
from link_helpers import ORIGIN, formation_message

from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import FieldBus
from companion.link.mavlink import CompanionMAVLink
from companion.link.signing import FleetSigning
from companion.link.transport import MemoryEndpoint

KEY = bytes(range(32))
NOW = 1_800_000_000.0


def _signer(link_id: int, key: bytes = KEY) -> FleetSigning:
    return FleetSigning(key, link_id, lambda: NOW)


def _sender(key: bytes | None = KEY, sysid: int = 1) -> CompanionMAVLink:
    mav = CompanionMAVLink(None, srcSystem=sysid, srcComponent=191)
    if key is not None:
        mav.enable_signing(_signer(sysid, key))
    return mav


def _frame(mav: CompanionMAVLink, seq: int) -> bytes:
    return bytes(formation_message(seq=seq).pack(mav))


def _unknown(msg_id: int, flags: int = 0) -> bytes:
    """A well-formed MAVLink 2 header and CRC of an id outside the dialect, no payload."""
    tail = bytes(13) if flags else b""
    return struct.pack("<BBBBBBBHB", 0xFD, 0, flags, 0, 0, 9, 1, msg_id & 0xFFFF,
                       msg_id >> 16) + b"\x00\x00" + tail


def _mavlink1_headers(size: int = 2048) -> bytes:
    """Short MAVLink 1 frames (heartbeat headers with a wrong CRC), the costly flood pattern."""
    one = bytes((0xFE, 0, 0, 1, 1, 0, 0, 0))
    return (one * (size // len(one) + 1))[:size]


@pytest.fixture
def bus():
    """A signed field bus on an in-memory endpoint, and the bytes pymavlink's parser is fed."""
    endpoint = MemoryEndpoint(2, 191)
    fb = FieldBus(endpoint, 2, signing=_signer(2), geo=ORIGIN)
    parsed: list[int] = []
    parse_char = endpoint.mav.parse_char

    def counting(data):
        parsed.append(len(data))
        return parse_char(data)

    endpoint.mav.parse_char = counting
    return fb, endpoint, parsed


def _deliver(endpoint: MemoryEndpoint, datagram: bytes) -> list:
    endpoint.inject(datagram)
    return endpoint.poll()


def test_valid_frames_and_unknown_ids_between_them_cost_no_byte_parsing(bus) -> None:
    _, endpoint, parsed = bus
    tx = _sender()
    datagram = _frame(tx, 1) + _unknown(40_000, flags=1) + _frame(tx, 2) + _unknown(12_345)
    got = _deliver(endpoint, datagram)
    assert [m.seq for m in got] == [1, 2]
    assert endpoint.stats.unknown == 2 and endpoint.stats.dropped() == 2
    assert parsed == []


def test_a_rejected_frame_ends_the_datagram_and_the_rest_is_counted_once(bus) -> None:
    _, endpoint, parsed = bus
    tx, forger = _sender(), _sender(key=bytes(32))
    datagram = _frame(tx, 1) + _frame(forger, 2) + _frame(tx, 3) + _frame(tx, 4)
    got = _deliver(endpoint, datagram)
    assert [m.seq for m in got] == [1]
    s = endpoint.stats
    assert s.bad_signature == 1 and s.discarded == 1 and s.received == 1
    assert sum(parsed) == len(_frame(forger, 9))


def test_unsigned_and_replayed_frames_are_classified_by_pymavlink(bus) -> None:
    _, endpoint, _ = bus
    tx = _sender()
    first = _frame(tx, 1)
    assert [m.seq for m in _deliver(endpoint, first)] == [1]
    assert _deliver(endpoint, first) == []
    assert _deliver(endpoint, _frame(_sender(key=None), 5)) == []
    assert endpoint.stats.replay == 1 and endpoint.stats.unsigned == 1


def test_a_datagram_of_mavlink1_headers_costs_one_frame_of_parsing(bus) -> None:
    _, endpoint, parsed = bus
    for _ in range(50):
        assert _deliver(endpoint, _mavlink1_headers()) == []
    assert sum(parsed) == 50 * 8
    s = endpoint.stats
    assert s.discarded == 50 and s.malformed + s.unsigned + s.garbage >= 50


def test_garbage_and_truncated_tails_are_one_count_each(bus) -> None:
    _, endpoint, parsed = bus
    tx = _sender()
    good = _frame(tx, 1)
    assert [m.seq for m in _deliver(endpoint, good + b"noise" * 300)] == [1]
    assert [m.seq for m in _deliver(endpoint, _frame(tx, 2) + _frame(tx, 3)[:-4])] == [2]
    assert _deliver(endpoint, b"\xfd") == []
    s = endpoint.stats
    assert s.garbage == 1 and s.truncated == 2 and parsed == []


def test_the_rule_delivers_what_the_plain_parser_delivers_for_valid_input() -> None:
    tx = _sender()
    frames = [_frame(tx, k) for k in range(6)]
    datagrams = [frames[0], frames[1] + frames[2], frames[3] + frames[4] + frames[5]]
    plain = CompanionMAVLink(None, srcSystem=2, srcComponent=191)
    plain.enable_signing(_signer(2))
    strict = CompanionMAVLink(None, srcSystem=2, srcComponent=191)
    strict.enable_signing(_signer(2))
    strict.whole_frames = True
    for d in datagrams:
        a, b = plain.feed(d), strict.feed(d)
        assert [m.get_msgbuf() for m in a] == [m.get_msgbuf() for m in b]
    assert plain.stats == strict.stats


def test_an_unsigned_bus_still_takes_mavlink1_frames_through_pymavlink() -> None:
    endpoint = MemoryEndpoint(2, 191)
    FieldBus(endpoint, 2, geo=ORIGIN)
    mav1 = mavlink.MAVLink(None, srcSystem=7, srcComponent=1)
    hb = mavlink.MAVLink_heartbeat_message(2, 3, 0, 0, 4, 3)
    v1 = bytes(hb.pack(mav1, force_mavlink1=True))
    v2 = bytes(formation_message(seq=4).pack(mavlink.MAVLink(None, 1, 191)))
    got = _deliver(endpoint, v1 + v2)
    assert [m.get_type() for m in got] == ["HEARTBEAT", "FORMATION"]
