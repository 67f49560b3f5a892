"""The one clock abstraction: cores are given ``now`` and never read a clock themselves.

Daemons run on :class:`WallClock` (monotonic seconds); the lockstep world runs the same cores on
:class:`SimClock`, which only moves when the world advances it.
"""

from __future__ import annotations

import time
from typing import Protocol


class Clock(Protocol):
    """Anything that tells the current time in seconds."""

    def now(self) -> float: ...


class WallClock:
    """Monotonic wall time (seconds since an arbitrary start), for daemons."""

    def now(self) -> float:
        return time.monotonic()


class SimClock:
    """Simulated time, advanced explicitly by the lockstep world."""

    def __init__(self, start: float = 0.0) -> None:
        self._t = float(start)

    def now(self) -> float:
        return self._t

    def advance(self, dt: float) -> float:
        if dt < 0:
            raise ValueError(f"SimClock cannot go back in time (dt={dt})")
        self._t += dt
        return self._t
