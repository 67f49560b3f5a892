"""CompanionMAVLink on the wire against plain pymavlink: ``decode_frames`` gives the same messages
and parser state as ``parse_buffer`` on a fresh parser, and ``send`` writes the same bytes as
``MAVLink.send``, for every message of the dialect, signed and unsigned."""

from __future__ import annotations

import io
import math

import numpy as np
import pytest

from companion.link.dialect import hybridswarm as mavlink
from companion.link.mavlink import CompanionMAVLink, decode_frames

KEY = bytes(range(32))
_INT_BITS = {"int8_t": (True, 8), "uint8_t": (False, 8), "int16_t": (True, 16),
             "uint16_t": (False, 16), "int32_t": (True, 32), "uint32_t": (False, 32),
             "int64_t": (True, 64), "uint64_t": (False, 64)}


def _scalar(rng: np.random.Generator, ctype: str):
    if ctype in _INT_BITS:
        signed, bits = _INT_BITS[ctype]
        if rng.random() < 0.3:
            return 0
        lo, hi = (-(2 ** (bits - 1)), 2 ** (bits - 1) - 1) if signed else (0, 2**bits - 1)
        return int(rng.integers(lo, hi, endpoint=True, dtype=np.int64)) if bits < 64 \
            else int(rng.integers(0, 2**62)) * (-1 if signed and rng.random() < 0.5 else 1)
    if ctype in ("float", "double"):
        return 0.0 if rng.random() < 0.3 else float(np.float32(rng.normal() * 1e3))
    raise AssertionError(ctype)


def _values(rng: np.random.Generator, msgtype: type) -> list:
    out = []
    for i, ctype in enumerate(msgtype.fieldtypes):
        n = msgtype.array_lengths[msgtype.orders[i]]
        if ctype == "char":
            size = int(rng.integers(1, n + 1)) if n else 1
            out.append(bytes(rng.integers(65, 91, size).tolist()))
        elif n:
            out.append([_scalar(rng, ctype) for _ in range(n)])
        else:
            out.append(_scalar(rng, ctype))
    return out


def _parser(signed: bool) -> CompanionMAVLink:
    mav = CompanionMAVLink(None, srcSystem=255, srcComponent=0)
    if signed:
        mav.signing.secret_key = KEY
    return mav


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return type(a) is type(b) and a == b


def _attributes(msg) -> dict:
    out = dict(vars(msg))
    out["_header"] = vars(msg._header)
    return out


def _state(mav: CompanionMAVLink) -> tuple:
    s = mav.signing
    return (mav.total_packets_received, mav.total_bytes_received, s.sig_count,
            s.goodsig_count, s.badsig_count, s.timestamp, dict(s.stream_timestamps))


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_every_message_decodes_as_pymavlink_does(signed: bool) -> None:
    rng = np.random.default_rng(46000)
    sender = mavlink.MAVLink(io.BytesIO(), srcSystem=7, srcComponent=191)
    if signed:
        sender.signing.secret_key = KEY
        sender.signing.link_id = 3
        sender.signing.timestamp = 10**9
        sender.signing.sign_outgoing = True
    sender.seq = 250
    checked = 0
    for msgtype in mavlink.mavlink_map.values():
        # Three frames of one type in one datagram: the sequence wraps, timestamps advance.
        data = b"".join(bytes(msgtype(*_values(rng, msgtype)).pack(sender)) for _ in range(3))
        fast, slow = _parser(signed), _parser(signed)
        got: list = []
        assert decode_frames(fast, mavlink, data, got) == len(data), msgtype.msgname
        want = slow.parse_buffer(data)
        assert len(got) == len(want) == 3
        for g, w in zip(got, want, strict=True):
            ga, wa = _attributes(g), _attributes(w)
            assert ga.keys() == wa.keys(), msgtype.msgname
            for key in wa:
                assert _same(ga[key], wa[key]), (msgtype.msgname, key, ga[key], wa[key])
        assert _state(fast) == _state(slow), msgtype.msgname
        checked += 1
    assert checked == len(mavlink.mavlink_map)


def test_a_bad_frame_stops_the_fast_path_where_it_starts() -> None:
    sender = mavlink.MAVLink(io.BytesIO(), srcSystem=7, srcComponent=191)
    good = bytes(mavlink.MAVLink_heartbeat_message(2, 3, 4, 5, 6, 3).pack(sender))
    bad = bytearray(mavlink.MAVLink_heartbeat_message(2, 3, 4, 5, 6, 3).pack(sender))
    bad[-1] ^= 0xFF
    out: list = []
    assert decode_frames(_parser(False), mavlink, good + bytes(bad) + good, out) == len(good)
    assert [m.get_type() for m in out] == ["HEARTBEAT"]


def test_unknown_message_ids_are_not_cached() -> None:
    """A flood of distinct unknown ids (issue 17: about 29 B each were cached, 470 MB for all
    2^24): each one stops the fast path and nothing is kept for it."""
    from companion.link import mavlink as link_mavlink

    decode_frames(_parser(False), mavlink, b"", [])
    cache = link_mavlink._DECODERS.setdefault(mavlink.__name__, {})
    before = len(cache)
    ids = [i for i in range(100_000, 120_000) if i not in mavlink.mavlink_map]
    for msg_id in ids:
        frame = bytes([0xFD, 1, 0, 0, 0, 7, 1, msg_id & 0xFF, (msg_id >> 8) & 0xFF,
                       msg_id >> 16, 0, 0, 0])
        assert decode_frames(_parser(False), mavlink, frame, []) == 0
    assert len(cache) == before <= len(mavlink.mavlink_map)


class _Sink:
    def __init__(self) -> None:
        self.frames: list[bytes] = []

    def write(self, data: bytes) -> None:
        self.frames.append(bytes(data))


@pytest.mark.parametrize("signed", [False, True], ids=["unsigned", "signed"])
def test_send_writes_what_pymavlink_writes(signed: bool) -> None:
    rng = np.random.default_rng(17)
    ours, theirs = _Sink(), _Sink()
    fast = CompanionMAVLink(ours, srcSystem=3, srcComponent=191)
    slow = mavlink.MAVLink(theirs, srcSystem=3, srcComponent=191)
    for mav in (fast, slow):
        mav.seq = 200
        if signed:
            mav.signing.secret_key = KEY
            mav.signing.link_id = 9
            mav.signing.timestamp = 5 * 10**8
            mav.signing.sign_outgoing = True
    for msgtype in mavlink.mavlink_map.values():
        values = _values(rng, msgtype)
        fast.send(msgtype(*values))
        slow.send(msgtype(*values))
    assert ours.frames == theirs.frames
    assert (fast.seq, fast.total_packets_sent, fast.total_bytes_sent) == \
        (slow.seq, slow.total_packets_sent, slow.total_bytes_sent)
    assert fast.stats.sent == len(mavlink.mavlink_map)
