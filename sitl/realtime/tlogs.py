"""The tlogs of a real-time run: each vehicle's link, tapped where it is served, and one merge.

In lockstep every frame passes through the world, which copies it to ``telemetry.tlog``. In real
time the frames of a vehicle link pass between a ``sitl vehicle`` and its daemon over UDP, so
``sitl vehicle --tlog FILE`` wraps its endpoint in a :class:`TappedEndpoint`: every datagram
it sends and every one it receives is split into its MAVLink frames and written with the wall
time (Unix seconds) to the vehicle's own tlog. The bus monitor writes the field bus the same way.
:func:`merge_tlogs` then interleaves the parts by timestamp into the run's ``telemetry.tlog``
(a stable merge: frames of one part keep their order).

The format is the standard tlog (:mod:`sitl.tlog`: an 8-byte big-endian microsecond stamp, then
one raw frame), which pymavlink's ``mavlogdump.py`` reads.
"""

from __future__ import annotations

import heapq
import time
from collections.abc import Callable, Iterable, Iterator
from pathlib import Path
from typing import Any

from sitl.tlog import TlogWriter, iter_records

__all__ = ["TappedEndpoint", "frames", "merge_tlogs"]

_V1, _V2 = 0xFE, 0xFD
_SIGNED = 0x01
_SIGNATURE_LEN = 13


def frames(data: bytes) -> Iterator[bytes]:
    """The whole MAVLink (v1 or v2) frames of a datagram, in order; bytes that start no frame
    and a frame cut short end the split (they are not telemetry anyone could read)."""
    at = 0
    while at + 3 <= len(data):
        magic = data[at]
        if magic == _V1:
            end = at + data[at + 1] + 8
        elif magic == _V2:
            end = at + data[at + 1] + 12 + (_SIGNATURE_LEN if data[at + 2] & _SIGNED else 0)
        else:
            return
        if end > len(data):
            return
        yield bytes(data[at:end])
        at = end


class TappedEndpoint:
    """A byte endpoint (``send_bytes`` / ``recv_bytes``, :mod:`sitl.autopilot.link`) that
    copies every frame both ways to ``tlog`` stamped with ``clock()`` (Unix seconds)."""

    def __init__(self, inner: Any, tlog: TlogWriter,
                 clock: Callable[[], float] = time.time) -> None:
        self.inner = inner
        self.tlog = tlog
        self.clock = clock
        self.datagram = getattr(inner, "datagram", True)

    def _copy(self, data: bytes) -> None:
        now = self.clock()
        for frame in frames(data):
            self.tlog.write(now, frame)

    def send_bytes(self, data: bytes) -> None:
        self._copy(data)
        self.inner.send_bytes(data)

    def recv_bytes(self) -> list[bytes]:
        chunks = self.inner.recv_bytes()
        for chunk in chunks:
            self._copy(chunk)
        return chunks

    def __getattr__(self, name: str) -> Any:
        return getattr(self.inner, name)


def merge_tlogs(parts: Iterable[Path], target: Path) -> int:
    """Write the records of every existing ``parts`` tlog to ``target`` in timestamp order;
    returns the number of records. A part cut short (a process killed mid-write) contributes
    the records before the cut."""

    def records(path: Path, rank: int) -> Iterator[tuple[int, int, int, bytes]]:
        try:
            for k, (usec, packet) in enumerate(iter_records(path)):
                yield usec, rank, k, packet
        except ValueError:
            return

    streams = [records(p, rank) for rank, p in enumerate(parts) if Path(p).exists()]
    count = 0
    with TlogWriter(target, epoch_s=0.0) as out:
        for usec, _, _, packet in heapq.merge(*streams):
            out.write(usec / 1e6, packet)
            count += 1
    return count
