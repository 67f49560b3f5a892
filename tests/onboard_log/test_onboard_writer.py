"""The daemon's onboard log (companion/daemons/onboard_log.py): records, rotation, the size
cap, a directory that cannot be written, a full disk and bytes that are no frame."""

from __future__ import annotations

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest
from onboard_helpers import EPOCH_S, START, Events, frame, onboard

from companion.clock import SimClock
from companion.daemons.onboard_log import NAME, open_onboard_log, part_name
from companion.link.mavlink import CompanionMAVLink
from companion.link.tlog import STAMP, split_records
from companion.link.transport import MemoryLink

REPO = Path(__file__).resolve().parents[2]


@pytest.fixture
def events():
    handler = Events("test.onboard")
    yield handler
    handler.close()


@pytest.mark.parametrize("threaded", [False, True])
def test_records_are_clock_stamped_raw_frames(tmp_path, events, threaded):
    clock = SimClock()
    log = onboard(tmp_path, events, clock, threaded=threaded)
    frames = [frame(seq=k, signed=k % 2 == 1) for k in range(5)]
    for k, f in enumerate(frames):
        clock.advance(0.25 if k else 0.0)
        log.record(f)
    log.close()
    path = tmp_path / part_name(2, START, 1)
    records, cut = split_records(path.read_bytes())
    assert cut == 0
    assert [p for _, p in records] == frames
    assert [u for u, _ in records] == [round((EPOCH_S + 0.25 * k) * 1e6) for k in range(5)]
    assert log.counters()["records"] == 5 and log.counters()["malformed"] == 0


def test_parts_rotate_within_the_cap_and_never_split_a_record(tmp_path, events):
    clock = SimClock()
    one = len(frame()) + STAMP.size
    log = onboard(tmp_path, events, clock, max_file=12 * one + 5)
    frames = [frame(seq=k) for k in range(31)]
    for f in frames:
        clock.advance(0.01)
        log.record(f)
    log.close()
    parts = sorted(tmp_path.glob("onboard-2-*.tlog"))
    assert [p.name for p in parts] == [part_name(2, START, k) for k in (1, 2, 3)]
    assert [p.stat().st_size for p in parts] == [12 * one, 12 * one, 7 * one]
    got = [pkt for p in parts for _, pkt in split_records(p.read_bytes())[0]]
    assert got == frames


def test_the_total_cap_deletes_the_oldest_parts_of_this_vehicle_only(tmp_path, events):
    one = len(frame()) + STAMP.size
    other = tmp_path / part_name(3, START, 1)
    other.write_bytes(b"x" * 10 * one)
    earlier = tmp_path / part_name(2, "20231231T235959.000Z", 1)
    earlier.write_bytes(b"y" * 12 * one)
    clock = SimClock()
    log = onboard(tmp_path, events, clock, max_file=12 * one, max_total=30 * one)
    for k in range(60):
        clock.advance(0.01)
        log.record(frame(seq=k))
    log.close()
    mine = sorted(p for p in tmp_path.glob("onboard-2-*.tlog"))
    assert sum(p.stat().st_size for p in mine) <= 30 * one
    assert not earlier.exists() and earlier.name in log.parts.deleted
    assert other.stat().st_size == 10 * one
    # the newest records are the ones kept: parts 4 and 5 of this start
    assert [NAME.match(p.name).group(3) for p in mine] == ["0004", "0005"]
    kept = [pkt for p in mine for _, pkt in split_records(p.read_bytes())[0]]
    assert kept == [frame(seq=k) for k in range(36, 60)]


def test_bytes_that_are_no_frame_are_counted_and_skipped(tmp_path, events):
    clock = SimClock()
    log = onboard(tmp_path, events, clock)
    good = frame(seq=1)
    for bad in (b"", b"\x00garbage", good[:-3], None, 12345, good + good[:4]):
        log.record(bad)
    log.record(good + frame(seq=2))
    log.close()
    records, cut = split_records((tmp_path / part_name(2, START, 1)).read_bytes())
    assert cut == 0
    # the whole frame in front of the cut one is kept; the two in one write are both kept
    assert [p for _, p in records] == [good, good, frame(seq=2)]
    assert log.counters()["malformed"] == 5


def ugv_config(directory: Path | None, enabled: bool = True):
    """configs/fleet/ugv-2.yaml with its onboard log in ``directory``."""
    import companion.config.ugv  # noqa: F401  (registers kind: ugv)
    from companion.config import load

    cfg = load(REPO / "configs" / "fleet" / "ugv-2.yaml").config
    onboard_cfg = cfg.logging.onboard.model_copy(
        update={"directory": directory, "enabled": enabled})
    return cfg.model_copy(
        update={"logging": cfg.logging.model_copy(update={"onboard": onboard_cfg})})


def test_an_unwritable_directory_is_one_event_and_no_log(tmp_path, events):
    blocker = tmp_path / "not-a-directory"
    blocker.write_text("a file where the log directory should be")
    cfg = ugv_config(blocker / "logs")
    assert open_onboard_log(cfg, SimClock(), lambda: EPOCH_S, events.log, {}) is None
    failed = events.named("onboard_log_failed")
    assert len(failed) == 1 and str(blocker / "logs") in failed[0]["path"], events.seen


def test_the_directory_is_the_configs_else_systemds_logs_directory(tmp_path, events):
    env = {"LOGS_DIRECTORY": f"{tmp_path / 'a'}:{tmp_path / 'b'}"}
    log = open_onboard_log(ugv_config(None), SimClock(), lambda: EPOCH_S, events.log, env)
    assert log is not None and log.parts.directory == tmp_path / "a"
    assert log.parts.path.name == part_name(2, START, 1)
    log.close()
    mine = open_onboard_log(ugv_config(tmp_path / "c"), SimClock(), lambda: EPOCH_S,
                            events.log, env)
    assert mine is not None and mine.parts.directory == tmp_path / "c"
    mine.close()
    assert open_onboard_log(ugv_config(None), SimClock(), lambda: EPOCH_S, events.log,
                            {}) is None
    assert open_onboard_log(ugv_config(tmp_path, enabled=False), SimClock(), lambda: EPOCH_S,
                            events.log, env) is None
    assert len(events.named("onboard_log_off")) == 2 and len(events.named("onboard_log")) == 2


def test_the_tap_logs_both_ways_and_changes_nothing(tmp_path, events):
    """A real in-memory link: what one side sends and what the other polls are logged, and
    the tapped side returns the same messages an untapped one would."""
    a, b = MemoryLink.pair(7, 1, 255, 191)
    clock = SimClock()
    log = onboard(tmp_path, events, clock, sysid=7)

    class Links:
        vehicle = b

        class bus:  # noqa: N801
            endpoint = a

    log.attach(Links)
    plain = CompanionMAVLink(None, 7, 1)
    sent = plain.heartbeat_encode(10, 3, 0, 0, 4)
    a.send(sent)
    got = b.poll()
    b.send(plain.heartbeat_encode(6, 8, 0, 0, 4))
    assert [m.get_type() for m in got] == ["HEARTBEAT"] and got[0].type == 10
    assert [m.type for m in a.poll()] == [6]
    log.close()
    records, _ = split_records((tmp_path / part_name(7, START, 1)).read_bytes())
    # a's write, b's poll of it, b's write, a's poll of that
    assert len(records) == 4
    assert records[0][1] == records[1][1] and records[2][1] == records[3][1]
    assert records[0][1] != records[2][1]


FULL_DISK = textwrap.dedent("""
    import json, logging, resource, signal, sys
    sys.path.insert(0, sys.argv[2])
    from onboard_helpers import Events, frame, onboard
    from companion.clock import SimClock
    signal.signal(signal.SIGXFSZ, signal.SIG_IGN)
    resource.setrlimit(resource.RLIMIT_FSIZE, (20_000, 20_000))
    events = Events("test.full")
    clock = SimClock()
    log = onboard(__import__("pathlib").Path(sys.argv[1]), events, clock, threaded=True)
    for k in range(4000):
        clock.advance(0.01)
        log.record(frame(seq=k))
    log.close()
    print(json.dumps({"events": events.seen, "counters": log.counters()}, default=str))
""")


def test_a_full_disk_is_one_event_and_logging_stops(tmp_path):
    """A real write error in the writer thread: the process may write files of 20 kB only
    (RLIMIT_FSIZE, as a full card refuses more), so the thread's write fails with EFBIG."""
    done = subprocess.run([sys.executable, "-c", FULL_DISK, str(tmp_path),
                           str(Path(__file__).parent)], capture_output=True, text=True,
                          timeout=60, cwd=REPO, check=True)
    out = json.loads(done.stdout)
    failed = [f for name, f in out["events"] if name == "onboard_log_failed"]
    assert len(failed) == 1, out
    assert "File too large" in failed[0]["error"] or "27" in failed[0]["error"]
    assert out["counters"]["failure"] is not None
    part = next(tmp_path.glob("onboard-2-*.tlog"))
    assert part.stat().st_size <= 20_000
    records, _ = split_records(part.read_bytes())
    assert 0 < len(records) < out["counters"]["records"]
