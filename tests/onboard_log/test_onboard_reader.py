"""Reading onboard logs back (sitl/onboard_read.py, sitl report): rotated parts and daemon
starts in order whatever order they are given in, a part cut short, a missing part, a file
renamed, a file that is no tlog."""

from __future__ import annotations

import random

import pytest
from onboard_helpers import EPOCH_S, Events, frame, onboard

from companion.clock import SimClock
from companion.link.tlog import STAMP
from sitl import log_report
from sitl.onboard_read import LogReadError, read_logs


@pytest.fixture
def events():
    handler = Events("test.onboard.read")
    yield handler
    handler.close()


def write_run(directory, events, start, first_seq, n, sysid=2, max_file=None, at=0.0):
    """``n`` frames from ``sysid``'s autopilot in parts of 12 records, 0.1 s apart, the clock
    starting at ``at``."""
    one = len(frame()) + STAMP.size
    clock = SimClock(at)
    log = onboard(directory, events, clock, sysid=sysid, start=start,
                  max_file=max_file or 12 * one)
    frames = [frame(sysid=sysid, seq=first_seq + k) for k in range(n)]
    for f in frames:
        clock.advance(0.1)
        log.record(f)
    log.close()
    return frames


def test_parts_and_starts_are_read_in_order_whatever_order_they_come_in(tmp_path, events):
    first = write_run(tmp_path, events, "20240101T000000.000Z", 0, 30)
    second = write_run(tmp_path, events, "20240101T001000.000Z", 100, 20, at=600.0)
    other = write_run(tmp_path, events, "20240101T000000.000Z", 500, 5, sysid=3)
    paths = sorted(tmp_path.glob("*.tlog"))
    assert len(paths) == 3 + 2 + 1
    random.Random(4).shuffle(paths)
    logs = read_logs(paths)
    assert sorted(logs) == [2, 3]
    assert [p for _, p in logs[3].records] == other
    assert [p for _, p in logs[2].records] == first + second
    assert [f.path.name[-9:-5] for f in logs[2].files] == ["0001", "0002", "0003", "0001",
                                                            "0002"]
    assert logs[2].start == pytest.approx(EPOCH_S)
    assert logs[2].truncated == 0 and logs[2].missing_parts == []


def test_a_last_record_cut_short_is_counted_and_dropped(tmp_path, events):
    frames = write_run(tmp_path, events, "20240101T000000.000Z", 0, 30)
    last = sorted(tmp_path.glob("*.tlog"))[-1]
    data = last.read_bytes()
    last.write_bytes(data[:-5])
    log = read_logs(sorted(tmp_path.glob("*.tlog")))[2]
    assert [p for _, p in log.records] == frames[:-1]
    summary = log.summary()
    assert summary["truncated_parts"] == 1
    assert summary["truncated_bytes"] == len(frame()) + STAMP.size - 5


def test_a_missing_part_is_reported(tmp_path, events):
    write_run(tmp_path, events, "20240101T000000.000Z", 0, 30)
    paths = sorted(tmp_path.glob("*.tlog"))
    log = read_logs([paths[0], paths[2]])[2]
    assert len(log.records) == 12 + 6
    assert len(log.missing_parts) == 1 and "parts 2 not given" in log.missing_parts[0]


def test_a_renamed_file_is_the_vehicle_whose_autopilot_speaks_in_it(tmp_path, events):
    frames = write_run(tmp_path, events, "20240101T000000.000Z", 0, 5, sysid=9)
    src = next(tmp_path.glob("*.tlog"))
    renamed = tmp_path / "truck.tlog"
    src.rename(renamed)
    log = read_logs([renamed])[9]
    assert [p for _, p in log.records] == frames and log.start is None


def test_a_file_that_is_no_tlog_is_named_with_its_offset(tmp_path, events):
    write_run(tmp_path, events, "20240101T000000.000Z", 0, 5)
    path = next(tmp_path.glob("*.tlog"))
    data = bytearray(path.read_bytes())
    one = len(frame()) + STAMP.size
    data[2 * one + STAMP.size] = 0x42
    path.write_bytes(bytes(data))
    with pytest.raises(LogReadError, match=rf"{path.name}: record at offset {2 * one}: "):
        read_logs([path])
    with pytest.raises(LogReadError, match="cannot read"):
        read_logs([tmp_path / "absent.tlog"])


def test_sitl_report_says_which_file_is_wrong(tmp_path, capsys):
    bad = tmp_path / "onboard-2-20240101T000000.000Z-0001.tlog"
    bad.write_bytes(b"\x00" * 40)
    assert log_report.main([str(bad), "--no-figures"]) == 2
    assert f"sitl report: {bad}: record at offset 0" in capsys.readouterr().err
