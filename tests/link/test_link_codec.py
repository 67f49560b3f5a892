"""companion.link.codec: byte-for-byte the frames pymavlink's ``msg.pack(mav)`` / ``mav.send`` give,
for random field values, signed and unsigned, across sequence wrap."""

from __future__ import annotations

import io
import struct

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega

from companion.link import codec
from companion.link.dialect import hybridswarm

#: every message the simulator and the companions send
SENT = ("HEARTBEAT", "SYS_STATUS", "GLOBAL_POSITION_INT", "LOCAL_POSITION_NED", "ATTITUDE",
        "GPS_RAW_INT", "SCALED_IMU", "SERVO_OUTPUT_RAW", "RC_CHANNELS", "RC_CHANNELS_OVERRIDE",
        "COMMAND_LONG", "COMMAND_ACK", "STATUSTEXT", "PARAM_VALUE",
        "SET_POSITION_TARGET_LOCAL_NED", "HOME_POSITION", "AUTOPILOT_VERSION",
        "GPS_GLOBAL_ORIGIN", "TIMESYNC", "MESSAGE_INTERVAL")
DIALECTS = (ardupilotmega, hybridswarm)
CASES = [(d, getattr(d, f"MAVLINK_MSG_ID_{name}")) for d in DIALECTS for name in SENT] + [
    (hybridswarm, hybridswarm.MAVLINK_MSG_ID_FORMATION)]

_INT_RANGES = {"int8_t": (-2**7, 2**7 - 1), "uint8_t": (0, 2**8 - 1),
               "int16_t": (-2**15, 2**15 - 1), "uint16_t": (0, 2**16 - 1),
               "int32_t": (-2**31, 2**31 - 1), "uint32_t": (0, 2**32 - 1),
               "int64_t": (-2**63, 2**63 - 1), "uint64_t": (0, 2**64 - 1)}


def _scalar(ctype: str) -> st.SearchStrategy:
    if ctype in _INT_RANGES:
        lo, hi = _INT_RANGES[ctype]
        # Zeros often, so that payload truncation is exercised.
        return st.one_of(st.just(0), st.integers(lo, hi))
    if ctype == "float":
        return st.one_of(st.just(0.0), st.floats(width=32))
    if ctype == "double":
        return st.one_of(st.just(0.0), st.floats())
    raise AssertionError(ctype)


def _field(msgtype: type, i: int) -> st.SearchStrategy:
    ctype = msgtype.fieldtypes[i]
    n = msgtype.array_lengths[msgtype.orders[i]]
    if ctype == "char":
        return st.binary(max_size=n) if n else st.binary(min_size=1, max_size=1)
    if n:
        return st.lists(_scalar(ctype), min_size=n, max_size=n)
    return _scalar(ctype)


def _values(msgtype: type) -> st.SearchStrategy:
    return st.tuples(*(_field(msgtype, i) for i in range(len(msgtype.fieldnames))))


def _mav(dialect, seq: int, sysid: int, compid: int):
    mav = dialect.MAVLink(io.BytesIO(), srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return mav


def _sign(mav, key: bytes, link_id: int, timestamp: int) -> None:
    mav.signing.secret_key = key
    mav.signing.link_id = link_id
    mav.signing.timestamp = timestamp
    mav.signing.sign_outgoing = True


def _twins(dialect, header: tuple[int, int, int], signing):
    """Two identical endpoints (ours for the codec, theirs for pymavlink), signed alike or not."""
    pair = _mav(dialect, *header), _mav(dialect, *header)
    if signing is not None:
        for mav in pair:
            _sign(mav, *signing)
    return pair


_header = st.tuples(st.integers(0, 255), st.integers(0, 255), st.integers(0, 255))
_signing = st.one_of(st.none(), st.tuples(st.binary(min_size=32, max_size=32),
                                          st.integers(0, 255), st.integers(0, 2**48 - 2)))


@pytest.mark.parametrize(("dialect", "msgid"), CASES,
                         ids=[f"{d.__name__.rsplit('.', 1)[1]}-{d.mavlink_map[i].msgname}"
                              for d, i in CASES])
@settings(max_examples=40, deadline=None)
@given(data=st.data(), header=_header, signing=_signing)
def test_pack_is_pymavlink_pack(dialect, msgid, data, header, signing):
    msgtype = dialect.mavlink_map[msgid]
    values = data.draw(_values(msgtype))
    ours, theirs = _twins(dialect, header, signing)
    expected = msgtype(*values).pack(theirs)
    assert codec.pack(ours, msgid, *values) == expected
    assert ours.signing.timestamp == theirs.signing.timestamp
    assert ours.seq == theirs.seq == header[0]


@pytest.mark.parametrize(("dialect", "msgid"), CASES[:3] + CASES[-3:])
@settings(max_examples=30, deadline=None)
@given(data=st.data(), header=_header, signing=_signing, count=st.integers(1, 300))
def test_encode_is_pymavlink_send(dialect, msgid, data, header, signing, count):
    """A run of sends (across the sequence wrap at 255) writes the same bytes and leaves the same
    sequence number, totals and signing timestamp."""
    msgtype = dialect.mavlink_map[msgid]
    values = data.draw(_values(msgtype))
    ours, theirs = _twins(dialect, header, signing)
    sent = b"".join(codec.encode(ours, msgid, *values) for _ in range(count))
    for _ in range(count):
        theirs.send(msgtype(*values))
    assert sent == theirs.file.getvalue()
    assert (ours.seq, ours.total_packets_sent, ours.total_bytes_sent, ours.signing.timestamp) == \
        (theirs.seq, theirs.total_packets_sent, theirs.total_bytes_sent,
         theirs.signing.timestamp)


@settings(max_examples=300, deadline=None)
@given(data=st.data(), header=_header, signing=_signing)
def test_every_message_of_the_dialect(data, header, signing):
    """Driven by the class metadata alone: any message of ardupilotmega (all common.xml and
    ardupilotmega.xml types, arrays and strings included) packs the same."""
    msgid = data.draw(st.sampled_from(sorted(ardupilotmega.mavlink_map)))
    msgtype = ardupilotmega.mavlink_map[msgid]
    values = data.draw(_values(msgtype))
    ours, theirs = _twins(ardupilotmega, header, signing)
    assert codec.pack(ours, msgid, *values) == msgtype(*values).pack(theirs)


def test_left_out_extension_fields_take_the_constructor_defaults():
    mav = _mav(ardupilotmega, 9, 255, 191)
    chans = (1500, 1600, 1000, 1500, 0, 0, 65535, 65535)
    expected = ardupilotmega.MAVLink_rc_channels_override_message(1, 1, *chans).pack(mav)
    assert codec.pack(mav, ardupilotmega.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE, 1, 1,
                      *chans) == expected
    with pytest.raises(TypeError):
        codec.pack(mav, ardupilotmega.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE, 1, 1, 1500)


def test_all_zero_payload_keeps_one_byte():
    mav = _mav(ardupilotmega, 0, 1, 1)
    frame = codec.pack(mav, ardupilotmega.MAVLINK_MSG_ID_HEARTBEAT, 0, 0, 0, 0, 0, 0)
    assert frame[1] == 1
    assert frame == ardupilotmega.MAVLink_heartbeat_message(0, 0, 0, 0, 0, 0).pack(mav)


def test_frames_parse_back_with_pymavlink():
    tx = _mav(hybridswarm, 250, 3, 191)
    _sign(tx, bytes(range(32)), 3, 10**12)
    rx = hybridswarm.MAVLink(None)
    rx.signing.secret_key = bytes(range(32))
    frames = [codec.encode(tx, hybridswarm.MAVLINK_MSG_ID_STATUSTEXT, 4, b"hello", 0, 0)
              for _ in range(10)]
    msgs = rx.parse_buffer(b"".join(frames))
    assert [m.text for m in msgs] == ["hello"] * 10
    assert [m.get_seq() for m in msgs] == [250, 251, 252, 253, 254, 255, 0, 1, 2, 3]
    assert all(m._signed for m in msgs)


def test_out_of_range_values_raise_like_pymavlink():
    mav = _mav(ardupilotmega, 0, 1, 1)
    with pytest.raises(struct.error):
        ardupilotmega.MAVLink_heartbeat_message(300, 0, 0, 0, 0, 0).pack(mav)
    with pytest.raises(struct.error):
        codec.pack(mav, ardupilotmega.MAVLINK_MSG_ID_HEARTBEAT, 300, 0, 0, 0, 0, 0)


def test_unknown_message_id_and_non_mavlink_object():
    mav = _mav(ardupilotmega, 0, 1, 1)
    with pytest.raises(KeyError):
        codec.pack(mav, hybridswarm.MAVLINK_MSG_ID_FORMATION, *([0] * 18))
    with pytest.raises(TypeError):
        codec.dialect_of(object())
    assert codec.dialect_of(mav) is ardupilotmega


def test_dialect_of_a_subclass():
    from companion.link.mavlink import CompanionMAVLink

    mav = CompanionMAVLink(None, srcSystem=2, srcComponent=191)
    assert codec.dialect_of(mav) is hybridswarm
    layout = codec.layout_for(mav, hybridswarm.MAVLINK_MSG_ID_FORMATION)
    assert layout is codec.layout(hybridswarm, hybridswarm.MAVLINK_MSG_ID_FORMATION)
    assert layout.name == "FORMATION"


@given(st.binary(max_size=300), st.integers(0, 255))
def test_crc_is_x25_with_the_extra_byte(data, extra):
    reference = ardupilotmega._x25crc_slow(data)
    reference.accumulate(bytes((extra,)))
    assert codec._crc_fast(data, bytes((extra,))) == reference.crc
    assert codec._crc_slow(data, bytes((extra,))) == reference.crc


def test_signing_without_a_key_is_refused():
    mav = _mav(ardupilotmega, 0, 1, 1)
    mav.signing.sign_outgoing = True
    with pytest.raises(ValueError):
        codec.pack(mav, ardupilotmega.MAVLINK_MSG_ID_HEARTBEAT, 1, 2, 3, 4, 5, 3)


@settings(max_examples=300, deadline=None)
@given(data=st.data())
def test_unpack_inverts_pack(data):
    """unpack(payload) gives values that pack to the same frame, for any message, truncated
    payload or not."""
    msgid = data.draw(st.sampled_from(sorted(ardupilotmega.mavlink_map)))
    msgtype = ardupilotmega.mavlink_map[msgid]
    values = data.draw(_values(msgtype))
    mav = _mav(ardupilotmega, 0, 1, 1)
    layout = codec.layout(ardupilotmega, msgid)
    frame = layout.pack(mav, *values)
    decoded = layout.unpack(frame[10:10 + frame[1]])
    assert len(decoded) == len(msgtype.fieldnames)
    assert layout.pack(mav, *decoded) == frame
    full = layout.payload(decoded)
    assert len(full) == layout.size
    assert layout.payload(layout.unpack(full + b"\x07")) == full  # a longer payload is cut


def test_unpack_matches_pymavlink_decode():
    mav = _mav(ardupilotmega, 0, 255, 191)
    msg = ardupilotmega.MAVLink_rc_channels_override_message(
        1, 1, 1500, 65535, 1700, 0, 0, 0, 0, 0, 1234, 0, 0, 0, 0, 0, 0, 0, 0, 0)
    frame = msg.pack(mav)
    decoded = ardupilotmega.MAVLink(None).parse_char(frame)
    layout = codec.layout(ardupilotmega, ardupilotmega.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE)
    assert frame[1] < layout.size  # truncated on the wire
    assert layout.unpack(frame[10:10 + frame[1]]) == tuple(
        getattr(decoded, name) for name in layout.fieldnames)
    assert layout.crc(frame[1:-2]) == decoded.get_crc() == int.from_bytes(frame[-2:], "little")
