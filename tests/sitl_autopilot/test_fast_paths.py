"""The autopilot's fast paths against plain reference implementations of the same rules:
RC override bookkeeping, the stream scheduler, the inbound RC_CHANNELS_OVERRIDE decoding."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.rc import (
    NUM_CHANNELS,
    PULSE_MAX,
    PULSE_MIN,
    RELEASE_EXT,
    UINT16_MAX,
    RcOverrides,
)
from sitl.autopilot.streams import StreamScheduler


class _ReferenceRc:
    """RC_CHANNELS_OVERRIDE rules written out channel by channel (sitl.autopilot.rc docstring)."""

    def __init__(self) -> None:
        self.value: dict[int, int] = {}
        self.stamp: dict[int, float] = {}

    def apply(self, channels, now):
        for i, raw in enumerate(channels):
            ch = i + 1
            leave = raw == UINT16_MAX if ch <= 8 else raw in (0, UINT16_MAX)
            release = raw == 0 if ch <= 8 else raw == RELEASE_EXT
            if leave:
                continue
            if release:
                self.value.pop(ch, None)
                self.stamp.pop(ch, None)
                continue
            self.value[ch] = min(max(raw, PULSE_MIN), PULSE_MAX)
            self.stamp[ch] = now

    def live(self, ch, now, timeout):
        if ch not in self.value or timeout == 0:
            return False
        return timeout < 0 or now - self.stamp[ch] <= timeout


_raw = st.one_of(st.sampled_from([0, UINT16_MAX, RELEASE_EXT, 1500, 799, 2201]),
                 st.integers(0, UINT16_MAX))
_frame = st.lists(_raw, min_size=NUM_CHANNELS, max_size=NUM_CHANNELS)


@settings(max_examples=200, deadline=None)
@given(frames=st.lists(st.tuples(_frame, st.floats(0.0, 2.0)), max_size=6),
       timeout=st.sampled_from([-1.0, 0.0, 0.5, 1.0]), probe=st.floats(0.0, 3.0))
def test_rc_overrides_follow_the_reference(frames, timeout, probe):
    rc, ref = RcOverrides(), _ReferenceRc()
    now = 0.0
    for chans, gap in frames:
        now += gap
        rc.apply(chans, now)
        ref.apply(chans, now)
    at = now + probe
    live = {ch: ref.live(ch, at, timeout) for ch in range(1, NUM_CHANNELS + 1)}
    assert rc.any_active(at, timeout) == any(live.values())
    assert rc.values(at, timeout) == {ch: ref.value[ch] if live[ch] else 1500 for ch in live}
    assert rc.values(at, timeout, 16) == {ch: v for ch, v in rc.values(at, timeout).items()
                                          if ch <= 16}
    assert rc.raw_values(at, timeout) == [ref.value[ch] if live[ch] else UINT16_MAX
                                          for ch in live]
    assert all(rc.is_overridden(ch, at, timeout) == live[ch] for ch in live)


def _reference_due(interval, nexts, now):
    out = []
    for msgid, iv in interval.items():
        if iv is None:
            continue
        nxt = nexts.get(msgid)
        if nxt is None or now + 1e-9 >= nxt:
            out.append(msgid)
            nexts[msgid] = (now if nxt is None or now - nxt > iv else nxt) + iv
    return out


@settings(max_examples=100, deadline=None)
@given(steps=st.lists(st.tuples(st.floats(0.0, 0.7), st.one_of(
    st.none(), st.tuples(st.sampled_from([0, 24, 30, 33]), st.sampled_from([-1, 0, 1e5, 3e5])))),
    max_size=60))
def test_stream_scheduler_matches_the_per_message_rule(steps):
    sched = StreamScheduler()
    interval = dict(sched._interval)
    nexts: dict[int, float] = {}
    now = 0.0
    for gap, change in steps:
        now += gap
        if change is not None:
            msgid, us = change
            before = sched.interval(msgid)
            assert sched.set_interval(msgid, us)
            if sched.interval(msgid) != before:
                # A new interval restarts the message's schedule; the same one leaves it.
                interval[msgid] = sched.interval(msgid)
                nexts.pop(msgid, None)
        assert sched.due(now) == _reference_due(interval, nexts, now)


def _rc_frame(gcs, target: int, chans: list[int]) -> bytes:
    return mavlink.MAVLink_rc_channels_override_message(target, 1, *chans).pack(gcs)


@settings(max_examples=40, deadline=None)
@given(chunks=st.lists(st.lists(st.tuples(st.sampled_from(["rc", "other-target", "bad-crc",
                                                            "heartbeat", "cut", "garbage"]),
                                          _frame), min_size=1, max_size=4),
                       min_size=1, max_size=5))
def test_rc_override_fast_path_has_the_effect_of_the_pymavlink_path(chunks):
    """Datagrams of RC_CHANNELS_OVERRIDE frames (with other frames, broken frames and garbage
    among them) leave the same vehicle and parser state through ``_fast_frames`` as through
    pymavlink alone."""
    from ap_helpers import Rig

    rigs = [Rig("rover"), Rig("rover")]
    rigs[1].vehicle._fast_frames = lambda data, now: 0
    gcs = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
    datagrams = []
    for chunk in chunks:
        data = b""
        for kind, chans in chunk:
            frame = _rc_frame(gcs, 2 if kind == "other-target" else 1, chans)
            if kind == "bad-crc":
                frame = frame[:-1] + bytes(((frame[-1] + 1) % 256,))
            elif kind == "heartbeat":
                frame = mavlink.MAVLink_heartbeat_message(6, 8, 0, 0, 0, 3).pack(gcs)
            elif kind == "cut":
                frame = frame[:-3]
            elif kind == "garbage":
                frame = b"\x01\x02\xfd"
            data += frame
        datagrams.append(data)
    for rig in rigs:
        for data in datagrams:
            rig.gcs.endpoint.send_bytes(data)
        rig.vehicle._receive(1.0)
    (fast, slow) = (rig.vehicle for rig in rigs)
    assert fast.stats == slow.stats
    assert fast.rc.raw_values(1.0, -1) == slow.rc.raw_values(1.0, -1)
    for attr in ("total_packets_received", "total_bytes_received", "total_receive_errors",
                 "expected_length", "buf", "buf_index", "have_prefix_error"):
        assert getattr(fast.mav, attr) == getattr(slow.mav, attr), attr
