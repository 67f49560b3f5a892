"""Field-bus signing: accepted, unsigned / wrong key / replay dropped and counted by kind,
monotonic persisted timestamps, key file rules."""

from __future__ import annotations

import os

import pytest
from link_helpers import formation_message

from companion.link.signing import (
    MAVLINK_SIGNING_EPOCH,
    FleetSigning,
    SigningError,
    TimestampStore,
    load_key_file,
    make_signing,
    mavlink_timestamp,
    passphrase_key,
)
from companion.link.transport import MemoryEndpoint

KEY = bytes(range(32))
OTHER_KEY = bytes(range(1, 33))
T0 = 1.75e9


class FakeWall:
    def __init__(self, t: float = T0) -> None:
        self.t = t

    def __call__(self) -> float:
        return self.t


def signed_endpoint(sysid, key=KEY, wall=None, store=None, link_id=None, **kw):
    ep = MemoryEndpoint(sysid, 191)
    signer = FleetSigning(key, sysid if link_id is None else link_id, wall or FakeWall(),
                          store=store, **kw)
    ep.mav.enable_signing(signer)
    return ep


def frames_of(sender, count=1, **fields):
    """Packed frames as sent by ``sender``."""
    captured: list[bytes] = []
    sender.deliver = captured.append
    for i in range(count):
        sender.send(formation_message(seq=i, **fields))
    return captured


def receive(receiver, frames):
    for f in frames:
        receiver.inject(f)
    return receiver.poll()


def test_signed_message_accepted():
    rx = signed_endpoint(2)
    frames = frames_of(signed_endpoint(1), 3)
    got = receive(rx, frames)
    assert [m.seq for m in got] == [0, 1, 2]
    assert all(m._signed for m in got)
    assert rx.stats.dropped() == 0


def test_unsigned_wrong_key_and_replay_each_dropped_and_counted():
    rx = signed_endpoint(2)
    genuine = frames_of(signed_endpoint(1), 2)
    unsigned = frames_of(MemoryEndpoint(1, 191), 3)
    forged = frames_of(signed_endpoint(1, key=OTHER_KEY), 4)

    assert receive(rx, genuine) != []
    assert receive(rx, unsigned) == []
    assert receive(rx, forged) == []
    assert receive(rx, genuine + genuine[:1]) == []
    s = rx.stats
    assert (s.received, s.unsigned, s.bad_signature, s.replay) == (2, 3, 4, 3)
    assert s.malformed == s.garbage == s.truncated == 0


def test_forged_frame_with_future_timestamp_does_not_shut_out_the_sender():
    wall = FakeWall()
    rx = signed_endpoint(2, wall=wall)
    forger = signed_endpoint(1, key=OTHER_KEY, wall=FakeWall(T0 + 3600.0))
    assert receive(rx, frames_of(forger, 1)) == []
    genuine = frames_of(signed_endpoint(1, wall=wall), 1)
    assert len(receive(rx, genuine)) == 1
    assert rx.stats.bad_signature == 1


def test_stale_new_stream_counts_as_replay():
    rx = signed_endpoint(2, wall=FakeWall(T0))
    old = frames_of(signed_endpoint(1, wall=FakeWall(T0 - 120.0)), 1)
    assert receive(rx, old) == []
    assert rx.stats.replay == 1


def test_frames_recorded_before_a_receiver_restarted_are_replays_to_it():
    """A receiver keeps the streams it has seen in memory only: frames recorded 5 s before it
    (re)started, within MAVLink's 60 s new-stream window, are still refused; the sender's live
    frames after the restart are taken, and so is a sender whose clock lags by less than the
    2 s skew."""
    wall = FakeWall(T0)
    leader = signed_endpoint(1, wall=wall)
    recorded = frames_of(leader, 3)
    wall.t = T0 + 5.0
    restarted = signed_endpoint(2, wall=wall)
    assert receive(restarted, recorded) == []
    assert restarted.stats.replay == 3
    assert len(receive(restarted, frames_of(leader, 2))) == 2
    lagging = frames_of(signed_endpoint(3, wall=FakeWall(T0 + 3.5)), 1)
    assert len(receive(restarted, lagging)) == 1


def test_allow_unsigned_takes_unsigned_but_never_bad_signatures():
    rx = signed_endpoint(2, allow_unsigned=True)
    assert len(receive(rx, frames_of(MemoryEndpoint(1, 191), 2))) == 2
    assert receive(rx, frames_of(signed_endpoint(1, key=OTHER_KEY), 1)) == []
    assert rx.stats.unsigned_accepted == 2
    assert rx.stats.bad_signature == 1 and rx.stats.unsigned == 0


def _timestamps(frames):
    return [int.from_bytes(f[-12:-6], "little") for f in frames]


def test_timestamps_rise_across_restarts_even_when_the_wall_clock_goes_back(tmp_path):
    path = tmp_path / "state" / "signing-1.ts"
    wall = FakeWall()
    first = frames_of(signed_endpoint(1, wall=wall, store=TimestampStore(path)), 50)
    assert path.exists()
    reserved = TimestampStore(path).load()
    assert reserved > max(_timestamps(first))

    wall.t = T0 - 3600.0
    second = frames_of(signed_endpoint(1, wall=wall, store=TimestampStore(path)), 50)
    wall.t = T0 + 10.0
    third = frames_of(signed_endpoint(1, wall=wall, store=TimestampStore(path)), 50)

    stamps = _timestamps(first + second + third)
    assert all(b > a for a, b in zip(stamps, stamps[1:], strict=False))
    rx_wall = FakeWall(T0 - 1.0)  # the receiver up before the first frame
    rx = signed_endpoint(2, wall=rx_wall)
    rx_wall.t = T0 + 10.0
    assert len(receive(rx, first + second + third)) == 150
    assert receive(rx, first[-1:] + second[-1:]) == []
    assert rx.stats.replay == 2


def test_reservation_is_written_ahead_and_rarely():
    wall = FakeWall()
    signer = FleetSigning(KEY, 1, wall, reserve_s=30.0)
    ep = MemoryEndpoint(1, 191)
    ep.mav.enable_signing(signer)
    frames = []
    ep.deliver = frames.append
    for step in range(100):
        wall.t = T0 + step * 0.1
        ep.send(formation_message())
    assert max(_timestamps(frames)) < signer.reserved
    assert signer.reservations_written == 1
    wall.t = T0 + 20.0
    ep.send(formation_message())
    assert signer.reservations_written == 2


def test_timestamp_units():
    assert mavlink_timestamp(MAVLINK_SIGNING_EPOCH) == 0
    assert mavlink_timestamp(MAVLINK_SIGNING_EPOCH + 1.5) == 150_000
    assert mavlink_timestamp(0.0) == 0


def test_key_file_raw_and_hex(tmp_path):
    raw = tmp_path / "raw.key"
    raw.write_bytes(KEY)
    raw.chmod(0o600)
    text = tmp_path / "hex.key"
    text.write_text(KEY.hex() + "\n")
    text.chmod(0o400)
    assert load_key_file(raw) == KEY
    assert load_key_file(text) == KEY


@pytest.mark.parametrize("mode", [0o644, 0o640, 0o604, 0o620])
def test_key_file_accessible_by_others_is_refused(tmp_path, mode):
    path = tmp_path / "fleet.key"
    path.write_bytes(KEY)
    path.chmod(mode)
    with pytest.raises(SigningError) as err:
        load_key_file(path)
    assert str(path) in str(err.value) and "chmod 600" in str(err.value)
    with pytest.raises(SigningError):
        make_signing(1, FakeWall(), key_file=path)


def test_bad_key_files(tmp_path):
    short = tmp_path / "short.key"
    short.write_bytes(b"abc")
    short.chmod(0o600)
    with pytest.raises(SigningError, match="32 raw bytes"):
        load_key_file(short)
    with pytest.raises(SigningError, match="cannot read"):
        load_key_file(tmp_path / "missing.key")
    with pytest.raises(SigningError, match="regular file"):
        os.chmod(tmp_path, 0o700)
        load_key_file(tmp_path)


def test_passphrase_key_is_sha256_and_signs():
    import hashlib

    assert passphrase_key("fleet secret") == hashlib.sha256(b"fleet secret").digest()
    signer = make_signing(3, FakeWall(), passphrase="fleet secret")
    assert signer.key == passphrase_key("fleet secret") and signer.link_id == 3
    with pytest.raises(SigningError):
        make_signing(3, FakeWall())


def test_corrupt_timestamp_file_is_refused(tmp_path):
    path = tmp_path / "ts"
    path.write_text("not a number")
    with pytest.raises(SigningError, match=str(path)):
        TimestampStore(path).load()


def test_default_timestamp_file():
    from pathlib import Path

    from companion.link.signing import default_timestamp_file

    env = {"STATE_DIRECTORY": "/var/lib/companion:/var/lib/other"}
    assert default_timestamp_file(3, env) == Path("/var/lib/companion/signing-3.ts")
    assert default_timestamp_file(4, {}) == Path("/var/lib/companion/signing-4.ts")
