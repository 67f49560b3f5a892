"""The standard MAVLink telemetry log (tlog) format: writing and splitting records.

A tlog is a sequence of records, each an 8-byte big-endian count of microseconds since the Unix
epoch followed by one raw MAVLink packet (v1 or v2, signed or not), exactly the bytes on the
wire. That is what pymavlink's ``mavutil.mavlogfile`` writes and reads (``mavlogdump.py``, and
MAVProxy's ``--logfile``); there is no header. A record's length is known only from its packet's
header (:func:`frame_length`), so a file is split by walking the frames.

:class:`TlogWriter` appends packets to one file (the simulator's ``telemetry.tlog``);
:func:`split_records` and :func:`iter_records` read them back. The companion daemons' onboard
logs (:mod:`companion.daemons.onboard_log`) write this format too; ``sitl.tlog`` decodes it.
"""

from __future__ import annotations

import math
import struct
import threading
from collections.abc import Iterator
from pathlib import Path

__all__ = ["STAMP", "TlogError", "TlogWriter", "frame_length", "iter_records", "split_records"]

#: a record's timestamp: microseconds since the Unix epoch, big-endian unsigned 64 bit
STAMP = struct.Struct(">Q")
_V1, _V2 = 0xFE, 0xFD
_SIGNED = 0x01
_SIGNATURE_LEN = 13


class TlogError(ValueError):
    """A tlog that cannot be split into records (where and why)."""


def frame_length(buf: bytes | bytearray | memoryview, at: int = 0) -> int:
    """The length of the MAVLink packet starting at ``buf[at]`` from its header: 8 + payload for
    MAVLink 1, 12 + payload (+ 13 when signed) for MAVLink 2. Raises :class:`TlogError` when no
    packet starts there (another start byte, or fewer than 3 header bytes)."""
    if at + 3 > len(buf):
        raise TlogError(f"offset {at}: {len(buf) - at} bytes are no MAVLink header")
    magic = buf[at]
    if magic == _V1:
        return buf[at + 1] + 8
    if magic == _V2:
        signed = buf[at + 2] & _SIGNED
        return buf[at + 1] + 12 + (_SIGNATURE_LEN if signed else 0)
    raise TlogError(f"offset {at}: 0x{magic:02x} is not a MAVLink start byte")


def split_records(buf: bytes, where: str = "tlog") -> tuple[list[tuple[int, bytes]], int]:
    """``buf`` split into ``(unix_time_us, packet_bytes)`` records, and the number of bytes of a
    last record cut short (0 when the file ends on a record boundary): a log whose writer lost
    power ends so. A record that is not a timestamped MAVLink packet before the end raises
    :class:`TlogError` naming ``where`` and the offset."""
    out: list[tuple[int, bytes]] = []
    at = 0
    n = len(buf)
    while at < n:
        start = at + STAMP.size
        if start + 3 > n:
            return out, n - at
        try:
            end = start + frame_length(buf, start)
        except TlogError as exc:
            raise TlogError(f"{where}: record at offset {at}: {exc}") from None
        if end > n:
            return out, n - at
        (usec,) = STAMP.unpack_from(buf, at)
        out.append((usec, buf[start:end]))
        at = end
    return out, 0


def iter_records(path: str | Path) -> Iterator[tuple[int, bytes]]:
    """Yield ``(unix_time_us, packet_bytes)`` per record of the file at ``path``. Raises
    :class:`TlogError` on a record that is not a MAVLink packet or is cut short (use
    :func:`split_records` to keep what precedes a cut)."""
    records, cut = split_records(Path(path).read_bytes(), str(path))
    yield from records
    if cut:
        raise TlogError(f"{path}: truncated record at the end ({cut} bytes)")


class TlogWriter:
    """Append MAVLink packets with timestamps to a tlog file.

    ``epoch_s`` is the Unix time of timestamp zero (use ``0.0`` to pass Unix times through
    unchanged). Writes are serialised by a lock, so the real-time world may call from several
    threads. Use as a context manager or call :meth:`close`.
    """

    def __init__(self, path: str | Path, epoch_s: float, append: bool = False):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.epoch_s = float(epoch_s)
        self._epoch_us = round(self.epoch_s * 1e6)
        self._file = open(self.path, "ab" if append else "wb")  # noqa: SIM115 (closed in close())
        self._lock = threading.Lock()
        self.records = 0
        self.bytes_written = 0

    def write(self, timestamp_s: float, packet: bytes | bytearray | memoryview) -> None:
        """Append one packet stamped with ``timestamp_s`` seconds after the epoch."""
        if not math.isfinite(timestamp_s):
            raise ValueError(f"timestamp not finite: {timestamp_s!r}")
        usec = self._epoch_us + round(float(timestamp_s) * 1e6)
        if usec < 0:
            raise ValueError(f"timestamp before the Unix epoch: {timestamp_s!r}")
        data = bytes(packet)
        if not data:
            return
        with self._lock:
            self._file.write(STAMP.pack(usec))
            self._file.write(data)
            self.records += 1
            self.bytes_written += STAMP.size + len(data)

    def flush(self) -> None:
        """Flush buffered records to the file."""
        with self._lock:
            self._file.flush()

    def close(self) -> None:
        """Flush and close; further writes raise ``ValueError``."""
        with self._lock:
            if not self._file.closed:
                self._file.close()

    def __enter__(self) -> TlogWriter:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
