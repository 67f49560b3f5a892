"""The daemon's onboard log: a size-capped, rotated tlog of both of its links.

Every frame on the vehicle link (what the autopilot sent and what the companion sent it) and on
the field bus (what arrived, what went out) is written as a standard tlog record
(:mod:`companion.link.tlog`: 8-byte big-endian Unix microseconds, then the raw frame), so
``mavlogdump.py`` and ``sitl report`` read it after a field day (docs/onboard-logs.md). Inbound,
the frames the endpoints accepted are logged (a frame the parser or the signing rejected is only
counted, in the link counters); outbound, every frame the node sent.

Files: ``onboard-<sysid>-<start>-<part>.tlog`` in the log directory, ``<start>`` the UTC time
the log was opened (``20240101T000000.000Z``), ``<part>`` counting from 1. A part holds at most
``max_file_bytes``; the next one is opened when a record would not fit, and the oldest parts of
this vehicle (any start) are deleted so that all of them stay within ``max_total_bytes``.

Timestamps come from the daemon's clock (:class:`companion.clock.Clock`) plus a fixed offset
taken once when the log opens (``wall time - clock.now()``), so they are Unix times that never
jump with the wall clock; in the lockstep world the clock is simulated.

Logging never blocks or breaks the loop: :meth:`OnboardLog.record` only appends to a buffer in
memory (a frame that is not one whole MAVLink packet is counted and skipped); the buffer is
handed over at :data:`CHUNK_BYTES` or every :data:`HANDOFF_S` to a writer, in the daemon a
thread with a bounded queue (a chunk that finds the queue full is dropped and counted). An
``OSError`` of the files (a full disk, a directory that cannot be written) is logged once as the
JSON event ``onboard_log_failed`` and logging stops; the daemon goes on.
"""

from __future__ import annotations

import contextlib
import logging
import os
import queue
import re
import threading
from collections.abc import Callable, Mapping
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

from companion.clock import Clock
from companion.daemons.logs import EventLog
from companion.link.tlog import STAMP, TlogError, frame_length

__all__ = ["CHUNK_BYTES", "HANDOFF_S", "NAME", "OnboardLog", "TlogParts", "log_directory",
           "open_onboard_log", "part_name"]

#: pending bytes handed to the writer at once
CHUNK_BYTES = 32 * 1024
#: the longest a record waits in memory before it is handed to the writer (s)
HANDOFF_S = 1.0
#: chunks the writer thread may have queued (a slow card): at most 2 MiB, or about a minute
QUEUE_CHUNKS = 64
#: the longest closing waits for the writer thread to finish (s)
CLOSE_TIMEOUT_S = 5.0
#: the smallest part: one record of the largest MAVLink 2 frame (8 + 280 bytes)
MIN_FILE_BYTES = STAMP.size + 280
#: an onboard log file's name: system id, start (UTC), part
NAME = re.compile(r"^onboard-(\d+)-(\d{8}T\d{6}\.\d{3}Z)-(\d+)\.tlog$")


def part_name(sysid: int, start: str, part: int) -> str:
    """``onboard-<sysid>-<start>-<part>.tlog`` (the part as 4 digits at least)."""
    return f"onboard-{int(sysid)}-{start}-{int(part):04d}.tlog"


def start_stamp(unix_s: float) -> str:
    """``20240101T000000.000Z``: a Unix time in UTC to the millisecond, as names carry it."""
    ms = round(unix_s * 1000)
    moment = datetime.fromtimestamp(ms // 1000, tz=UTC)
    return f"{moment:%Y%m%dT%H%M%S}.{ms % 1000:03d}Z"


class TlogParts:
    """The files of one onboard log: parts of at most ``max_file_bytes`` in ``directory``,
    all parts of ``sysid`` there within ``max_total_bytes``. Every method may raise
    ``OSError``; nothing here knows of threads."""

    def __init__(self, directory: Path, sysid: int, start: str, max_file_bytes: int,
                 max_total_bytes: int) -> None:
        if max_file_bytes < MIN_FILE_BYTES:
            raise ValueError(f"max_file_bytes must be >= {MIN_FILE_BYTES} (got {max_file_bytes})")
        if max_total_bytes < max_file_bytes:
            raise ValueError(f"max_total_bytes ({max_total_bytes}) must be >= max_file_bytes "
                             f"({max_file_bytes})")
        self.directory = Path(directory)
        self.sysid = int(sysid)
        self.start = start
        self.max_file_bytes = int(max_file_bytes)
        self.max_total_bytes = int(max_total_bytes)
        self.part = 0
        self.size = 0
        self.deleted: list[str] = []
        self._file: Any = None

    @property
    def path(self) -> Path:
        """The part being written (the next one before the first is open)."""
        return self.directory / part_name(self.sysid, self.start, max(self.part, 1))

    def open(self) -> None:
        """Create the directory and the first part."""
        self.directory.mkdir(parents=True, exist_ok=True)
        self._next_part()

    def _next_part(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None
        while True:
            self.part += 1
            self._make_room()
            try:
                self._file = open(self.path, "xb")  # noqa: SIM115 (closed in close/_next_part)
            except FileExistsError:
                continue
            self.size = 0
            return

    def _make_room(self) -> None:
        """Delete this vehicle's oldest parts until they and a full new part fit the cap."""
        mine = []
        with os.scandir(self.directory) as entries:
            for entry in entries:
                m = NAME.match(entry.name)
                if m and int(m.group(1)) == self.sysid and entry.is_file():
                    mine.append(((m.group(2), int(m.group(3))), entry.path,
                                 entry.stat().st_size))
        mine.sort()
        total = sum(size for _, _, size in mine)
        for _, path, size in mine:
            if total + self.max_file_bytes <= self.max_total_bytes:
                break
            os.remove(path)
            self.deleted.append(os.path.basename(path))
            total -= size

    def write(self, records: list[bytes]) -> None:
        """Append whole records, opening the next part when one would not fit."""
        batch: list[bytes] = []
        size = self.size
        for rec in records:
            if size + len(rec) > self.max_file_bytes and size > 0:
                self._file.write(b"".join(batch))
                batch = []
                self._next_part()
                size = 0
            batch.append(rec)
            size += len(rec)
        if batch:
            self._file.write(b"".join(batch))
        self.size = size
        self._file.flush()

    def close(self) -> None:
        if self._file is not None:
            self._file.close()
            self._file = None


class _Writer:
    """What takes the chunks: :class:`TlogParts` called in place (``threaded`` false, the
    lockstep world) or from a thread behind a bounded queue (the daemon)."""

    def __init__(self, parts: TlogParts, threaded: bool,
                 failed: Callable[[BaseException], None]) -> None:
        self.parts = parts
        self.failed = failed
        self.dead = False
        self._queue: queue.Queue[list[bytes] | None] | None = None
        self._thread: threading.Thread | None = None
        if threaded:
            self._queue = queue.Queue(QUEUE_CHUNKS)
            self._thread = threading.Thread(target=self._run, name="onboard-log", daemon=True)
            self._thread.start()

    def put(self, chunk: list[bytes]) -> bool:
        """Hand a chunk over; False when it was dropped (the queue is full)."""
        if self._queue is None:
            self._write(chunk)
            return True
        try:
            self._queue.put_nowait(chunk)
        except queue.Full:
            return False
        return True

    def _write(self, chunk: list[bytes]) -> None:
        if self.dead:
            return
        try:
            self.parts.write(chunk)
        except Exception as exc:  # noqa: BLE001 - a full disk, a bad directory: stop logging
            self._die(exc)

    def _die(self, exc: BaseException) -> None:
        self.dead = True
        with contextlib.suppress(OSError):
            self.parts.close()
        self.failed(exc)

    def _run(self) -> None:
        assert self._queue is not None
        while True:
            chunk = self._queue.get()
            if chunk is None:
                return
            self._write(chunk)

    def close(self) -> None:
        if self._queue is not None and self._thread is not None:
            with contextlib.suppress(queue.Full):
                self._queue.put(None, timeout=CLOSE_TIMEOUT_S)
            self._thread.join(CLOSE_TIMEOUT_S)
        if not self.dead:
            try:
                self.parts.close()
            except OSError as exc:
                self._die(exc)


class OnboardLog:
    """The onboard log of one daemon (module docstring): :meth:`attach` it to the node's links,
    :meth:`close` it at exit. ``epoch_s`` is the Unix time of ``clock`` zero."""

    def __init__(self, parts: TlogParts, clock: Clock, epoch_s: float, log: EventLog,
                 threaded: bool = True) -> None:
        self.parts = parts
        self.clock = clock
        self.epoch_us = round(float(epoch_s) * 1e6)
        self.log = log
        self.records = 0
        self.bytes = 0
        self.malformed = 0
        self.dropped = 0
        self.failure: str | None = None
        self._pending: list[bytes] = []
        self._pending_bytes = 0
        self._pending_since = 0.0
        self._closed = False
        parts.open()
        self._writer = _Writer(parts, threaded, self._failed)

    @property
    def active(self) -> bool:
        """Whether records are still being written."""
        return self.failure is None and not self._closed

    def record(self, data: bytes | bytearray | memoryview) -> None:
        """Log the frame(s) in ``data`` at the clock's now. Never raises: bytes that are not
        whole MAVLink packets are counted in :attr:`malformed` and skipped."""
        if self.failure is not None or self._closed:
            return
        try:
            now = self.clock.now()
            stamp = STAMP.pack(self.epoch_us + round(now * 1e6))
            buf = bytes(data)
            at, n = 0, len(buf)
            while at < n:
                end = at + frame_length(buf, at)
                if end > n:
                    raise TlogError(f"offset {at}: frame longer than the {n} bytes given")
                rec = stamp + buf[at:end]
                if not self._pending:
                    self._pending_since = now
                self._pending.append(rec)
                self._pending_bytes += len(rec)
                self.records += 1
                at = end
            if self._pending_bytes >= CHUNK_BYTES or now - self._pending_since >= HANDOFF_S:
                self._hand_over()
        except Exception:  # noqa: BLE001 - a log must never break the loop
            self.malformed += 1

    def _hand_over(self) -> None:
        chunk, size = self._pending, self._pending_bytes
        self._pending, self._pending_bytes = [], 0
        if not chunk:
            return
        if self._writer.put(chunk):
            self.bytes += size
            return
        if not self.dropped:
            self.log.warning("onboard_log_behind", path=str(self.parts.path), records=len(chunk),
                             note="the writer is behind (a slow card?): records dropped")
        self.dropped += len(chunk)

    def _failed(self, exc: BaseException) -> None:
        if self.failure is not None:
            return
        self.failure = f"{type(exc).__name__}: {exc}"
        self.log.error("onboard_log_failed", path=str(self.parts.path), error=self.failure,
                       records=self.records, note="onboard logging stopped; the daemon goes on")

    def attach(self, links: Any) -> None:
        """Log the node's vehicle link and field bus (``links.vehicle``,
        ``links.bus.endpoint``): every frame written, every message a poll returns."""
        tap_endpoint(links.vehicle, self.record)
        tap_endpoint(links.bus.endpoint, self.record)

    def counters(self) -> dict[str, Any]:
        """What the log did: records, bytes handed to the files, parts, skipped and dropped."""
        return {"records": self.records, "bytes": self.bytes, "parts": self.parts.part,
                "malformed": self.malformed, "dropped": self.dropped,
                "deleted": len(self.parts.deleted), "failure": self.failure}

    def close(self) -> None:
        """Write what is pending and close the files (waits for the writer thread)."""
        if self._closed:
            return
        if self.failure is None:
            self._hand_over()
        self._closed = True
        self._writer.close()


def tap_endpoint(endpoint: Any, record: Callable[[bytes], None]) -> None:
    """Make the transport endpoint's ``write`` and ``poll`` pass every frame to ``record`` as
    well (the raw bytes written; each polled message's ``_msgbuf``). The transport is the one
    ``endpoint``'s MAVLink object writes through (``endpoint.mav.file``), so what a wrapper
    around it sends or polls (the UGV's start-up parameter check) is logged too. Only that
    instance changes; what it does and returns stays the same."""
    transport = getattr(getattr(endpoint, "mav", None), "file", None)
    if transport is not None and hasattr(transport, "write") and hasattr(transport, "poll"):
        endpoint = transport
    write, poll = endpoint.write, endpoint.poll

    def tapped_write(buf: bytes | bytearray) -> None:
        write(buf)
        record(buf)

    def tapped_poll() -> list[Any]:
        messages = poll()
        for msg in messages:
            raw = getattr(msg, "_msgbuf", None)
            if raw is not None:
                record(raw)
        return messages

    endpoint.write = tapped_write
    endpoint.poll = tapped_poll


def log_directory(cfg: Any, env: Mapping[str, str]) -> Path | None:
    """Where the daemon's onboard log goes: ``logging.onboard.directory``, else systemd's
    ``$LOGS_DIRECTORY`` (the first when it lists several), else None (no log)."""
    onboard = cfg.logging.onboard
    if onboard.directory is not None:
        return Path(onboard.directory)
    logs = env.get("LOGS_DIRECTORY", "").split(":")[0]
    return Path(logs) if logs else None


def open_onboard_log(cfg: Any, clock: Clock, wall: Callable[[], float], log: EventLog,
                     env: Mapping[str, str], threaded: bool = True) -> OnboardLog | None:
    """The onboard log of a daemon config, opened, or None (logged as ``onboard_log_off`` when
    disabled or without a directory, ``onboard_log_failed`` when it cannot be opened)."""
    from companion.config.common import MB

    onboard = cfg.logging.onboard
    directory = log_directory(cfg, env) if onboard.enabled else None
    if directory is None:
        reason = ("logging.onboard.enabled is false" if not onboard.enabled
                  else "no logging.onboard.directory and no $LOGS_DIRECTORY")
        log.info("onboard_log_off", reason=reason)
        return None
    epoch_s = wall() - clock.now()
    parts = TlogParts(directory, int(cfg.vehicle.sysid), start_stamp(epoch_s + clock.now()),
                      int(onboard.max_file_mb * MB), int(onboard.max_total_mb * MB))
    try:
        out = OnboardLog(parts, clock, epoch_s, log, threaded)
    except OSError as exc:
        log.error("onboard_log_failed", path=str(parts.path), error=f"{type(exc).__name__}: "
                  f"{exc}", note="no onboard log; the daemon goes on")
        return None
    log.event(logging.INFO, "onboard_log", path=str(parts.path),
              max_file_mb=onboard.max_file_mb, max_total_mb=onboard.max_total_mb,
              deleted=parts.deleted)
    return out
