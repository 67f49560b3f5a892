"""Reading the vehicles' onboard logs: files grouped by vehicle, parts in order, frames sorted
by link.

A daemon writes ``onboard-<sysid>-<start>-<part>.tlog`` (:mod:`companion.daemons.onboard_log`):
one set of parts per daemon start, each part a standard tlog. :func:`read_logs` takes any
number of such files (in any order), groups them by vehicle, orders each vehicle's sets by
their start and the parts of a set by number, and splits every part into records
(:func:`companion.link.tlog.split_records`). A part whose last record was cut short (the vehicle
lost power while writing) keeps the records before the cut; the cut is counted. A gap in a set's
part numbers (the oldest parts deleted by the size cap, or a part not copied) is reported.

One log holds both links of its vehicle; a frame's link and direction follow from its ids:

* from the vehicle's own system id with a component other than the companion's
  (:data:`COMPANION_COMPONENT`): the autopilot's telemetry (vehicle link, in);
* from the companion's GCS id (:data:`GCS_SYSID`): what the companion sent its autopilot;
* from the vehicle's own system id and the companion's component: what it broadcast on the bus;
* from any other system: what it heard on the field bus.

A file whose name does not say its vehicle is taken to be that of the system whose frames come
from a component other than the companion's (only the own autopilot's do).
"""

from __future__ import annotations

import re
from collections import Counter
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path

from companion.daemons.onboard_log import NAME
from companion.link.tlog import TlogError, split_records

__all__ = ["COMPANION_COMPONENT", "GCS_SYSID", "LogFile", "LogReadError", "VehicleLog",
           "read_logs", "start_time"]

#: the component id the companion sends with (MAV_COMP_ID_ONBOARD_COMPUTER, the config default)
COMPANION_COMPONENT = 191
#: the system id the companion sends to its autopilot with (the config's ``gcs_sysid`` default)
GCS_SYSID = 255
_START = re.compile(r"^(\d{8}T\d{6})\.(\d{3})Z$")


class LogReadError(ValueError):
    """An onboard log that cannot be read (the file and the problem)."""


def start_time(stamp: str) -> float:
    """The Unix time of a name's ``20240101T000000.000Z``."""
    m = _START.match(stamp)
    if m is None:
        raise ValueError(f"not a start stamp: {stamp!r}")
    moment = datetime.strptime(m.group(1), "%Y%m%dT%H%M%S").replace(tzinfo=UTC)
    return moment.timestamp() + int(m.group(2)) / 1000.0


@dataclass
class LogFile:
    """One part: where it is, whose it is, and what it held."""

    path: Path
    sysid: int
    start: float | None
    part: int
    records: list[tuple[int, bytes]]
    truncated_bytes: int

    @property
    def first_us(self) -> int | None:
        return self.records[0][0] if self.records else None


@dataclass
class VehicleLog:
    """Every record of one vehicle's onboard log, in order (parts and sets joined)."""

    sysid: int
    files: list[LogFile]
    records: list[tuple[int, bytes]] = field(default_factory=list)
    missing_parts: list[str] = field(default_factory=list)

    @property
    def start(self) -> float | None:
        """The earliest start a file name gives (Unix seconds), None when none does."""
        starts = [f.start for f in self.files if f.start is not None]
        return min(starts) if starts else None

    @property
    def truncated(self) -> int:
        """How many parts ended in a record cut short."""
        return sum(1 for f in self.files if f.truncated_bytes)

    def summary(self) -> dict[str, object]:
        """What the report says of this log."""
        first = self.records[0][0] / 1e6 if self.records else None
        last = self.records[-1][0] / 1e6 if self.records else None
        return {"sysid": self.sysid, "files": [str(f.path) for f in self.files],
                "records": len(self.records), "truncated_parts": self.truncated,
                "truncated_bytes": sum(f.truncated_bytes for f in self.files),
                "missing_parts": self.missing_parts, "first_unix_s": first,
                "last_unix_s": last}


def frame_ids(packet: bytes) -> tuple[int, int, int]:
    """``(system id, component id, message id)`` from a MAVLink 1 or 2 header."""
    if packet[0] == 0xFD:
        return packet[5], packet[6], packet[7] | packet[8] << 8 | packet[9] << 16
    return packet[3], packet[4], packet[5]


def _owner(records: list[tuple[int, bytes]], path: Path) -> int:
    """The vehicle of a log whose name does not say it: the system sending from a component
    other than the companion's (its autopilot)."""
    counts: Counter[int] = Counter()
    for _, packet in records:
        src, comp, _ = frame_ids(packet)
        if comp != COMPANION_COMPONENT and src != GCS_SYSID:
            counts[src] += 1
    if not counts:
        raise LogReadError(f"{path}: no autopilot frames, so no vehicle: name the file "
                           f"onboard-<sysid>-<start>-<part>.tlog")
    return counts.most_common(1)[0][0]


def read_file(path: str | Path) -> LogFile:
    """One part, split into records; raises :class:`LogReadError` naming the file."""
    p = Path(path)
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise LogReadError(f"{p}: cannot read: {exc.strerror or exc}") from None
    try:
        records, cut = split_records(data, str(p))
    except TlogError as exc:
        raise LogReadError(str(exc)) from None
    m = NAME.match(p.name)
    if m is not None:
        return LogFile(p, int(m.group(1)), start_time(m.group(2)), int(m.group(3)), records,
                       cut)
    return LogFile(p, _owner(records, p), None, 1, records, cut)


def read_logs(paths: list[str | Path]) -> dict[int, VehicleLog]:
    """The onboard logs of ``paths`` by vehicle system id (module docstring). Raises
    :class:`LogReadError` for a file that cannot be read or split, or for none at all."""
    if not paths:
        raise LogReadError("no onboard log given")
    files = [read_file(p) for p in dict.fromkeys(Path(p) for p in paths)]
    out: dict[int, VehicleLog] = {}
    for sysid in sorted({f.sysid for f in files}):
        mine = [f for f in files if f.sysid == sysid]
        sets: dict[float | str, list[LogFile]] = {}
        for f in mine:
            sets.setdefault(f.start if f.start is not None else str(f.path), []).append(f)

        def first(parts: list[LogFile]) -> float:
            stamps = [f.first_us for f in parts if f.first_us is not None]
            return min(stamps) if stamps else float("inf")

        log = VehicleLog(sysid, [])
        for parts in sorted(sets.values(), key=lambda ps: (ps[0].start or 0.0, first(ps))):
            parts.sort(key=lambda f: f.part)
            numbers = [f.part for f in parts if f.start is not None]
            if numbers:
                gaps = sorted(set(range(1, numbers[-1] + 1)) - set(numbers))
                if gaps:
                    log.missing_parts.append(
                        f"{parts[0].path.name}: parts {', '.join(map(str, gaps))} not given "
                        "(deleted by the size cap, or not copied)")
            for f in parts:
                log.files.append(f)
                log.records.extend(f.records)
        log.records.sort(key=lambda r: r[0])  # stable: sets whose clocks overlap interleave
        out[sysid] = log
    return out
