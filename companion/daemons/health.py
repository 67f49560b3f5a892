"""Which of a node's links came and went: the events a daemon logs when its health changes.

A node's ``links.health(now)`` (:meth:`companion.nodes.common.NodeLinks.health`) says, each
step, whether the autopilot is heard, the own position is fresh with a fix and (for a follower)
the leader is heard. :class:`HealthWatch` turns that into one event per change, so the journal
shows "autopilot lost" and "autopilot back" once each instead of nothing (the node itself
already stops the vehicle safely; docs/failsafes.md). :class:`FloodWatch` does the same for a
link under a flood of input.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any


@dataclass(frozen=True)
class HealthChange:
    """``what`` (``autopilot``, ``position``, ``leader``) turned ``ok`` (or not) at ``time``;
    ``since`` is when it last changed (``None``: first report)."""

    what: str
    ok: bool
    time: float
    since: float | None

    @property
    def event(self) -> str:
        return f"{self.what}_{'up' if self.ok else 'lost'}"


class HealthWatch:
    """Remembers the last health report and what changed in the next one.

    A link first reported down is not reported at once (a daemon starts before its autopilot
    answers, before the leader is heard): only when it is still down ``grace_s`` later, once.
    """

    def __init__(self, grace_s: float = 5.0) -> None:
        self.grace_s = grace_s
        #: what -> (ok, since when, reported)
        self._state: dict[str, tuple[bool, float, bool]] = {}

    def update(self, now: float, health: dict[str, bool]) -> list[HealthChange]:
        """The changes of ``health`` since the last update."""
        changes = []
        for what, ok in health.items():
            previous = self._state.get(what)
            if previous is None:
                self._state[what] = (ok, now, ok)
                if ok:
                    changes.append(HealthChange(what, True, now, None))
                continue
            was_ok, since, reported = previous
            if was_ok != ok:
                self._state[what] = (ok, now, True)
                if reported or ok:
                    changes.append(HealthChange(what, ok, now, since if reported else None))
            elif not reported and now - since >= self.grace_s:
                self._state[what] = (ok, since, True)
                changes.append(HealthChange(what, ok, now, None))
        return changes


#: drop kinds of :class:`companion.link.mavlink.LinkStats`, in the order a status line names them
DROP_KINDS = ("bad_signature", "replay", "unsigned", "malformed", "garbage", "truncated",
              "oversized", "unknown", "discarded", "foreign", "overflow", "kernel_dropped")


def rejections(stats: Any) -> str:
    """``"bad_signature 12, unknown 3"``: the drop kinds of a link's stats that are not zero."""
    return ", ".join(f"{k} {getattr(stats, k)}" for k in DROP_KINDS if getattr(stats, k))


@dataclass(frozen=True)
class FloodChange:
    """A link's flood began (``started``) or has been over for a while; ``fields`` for the log."""

    link: str
    started: bool
    fields: dict[str, Any]

    @property
    def event(self) -> str:
        return f"{self.link}_flood" if self.started else f"{self.link}_flood_over"


@dataclass
class _LinkWindow:
    time: float
    steps: int
    rejected: int
    saturated: int
    kernel_dropped: int
    flood_since: float | None = None
    last_sign: float = 0.0
    rejected_at_start: int = 0


class FloodWatch:
    """Tells when a link is flooded: once a ``period_s``, a link whose polls stopped at their
    budget, whose kernel buffer overflowed, or that rejected at least ``rejected_per_s`` frames a
    second is flooded; one change when that starts (with the window's numbers: rejections and
    kernel drops a second, saturated polls, the loop's rate) and one when no sign was seen for
    ``quiet_s`` (with the flood's duration and rejections)."""

    def __init__(self, period_s: float = 1.0, quiet_s: float = 5.0,
                 rejected_per_s: float = 200.0) -> None:
        self.period_s = period_s
        self.quiet_s = quiet_s
        self.rejected_per_s = rejected_per_s
        self._windows: dict[str, _LinkWindow] = {}

    def update(self, now: float, steps: int, links: dict[str, Any]) -> list[FloodChange]:
        """``links``: name -> its :class:`~companion.link.mavlink.LinkStats`; ``steps``: the
        loop's step count so far."""
        changes = []
        for name, stats in links.items():
            w = self._windows.get(name)
            if w is None:
                self._windows[name] = _LinkWindow(now, steps, stats.dropped(),
                                                  stats.saturated_polls, stats.kernel_dropped)
                continue
            dt = now - w.time
            if dt < self.period_s:
                continue
            rejected = stats.dropped()
            saturated = stats.saturated_polls - w.saturated
            kernel = stats.kernel_dropped - w.kernel_dropped
            rate = (rejected - w.rejected) / dt
            if saturated or kernel or rate >= self.rejected_per_s:
                w.last_sign = now
                if w.flood_since is None:
                    w.flood_since = now
                    w.rejected_at_start = w.rejected
                    changes.append(FloodChange(name, True, {
                        "rejected_per_s": round(rate, 1),
                        "kernel_dropped_per_s": round(kernel / dt, 1),
                        "saturated_polls": saturated,
                        "loop_hz": round((steps - w.steps) / dt, 2),
                    }))
            elif w.flood_since is not None and now - w.last_sign >= self.quiet_s:
                changes.append(FloodChange(name, False, {
                    "duration_s": round(w.last_sign - w.flood_since, 1),
                    "rejected": rejected - w.rejected_at_start,
                }))
                w.flood_since = None
            w.time, w.steps, w.rejected = now, steps, rejected
            w.saturated, w.kernel_dropped = stats.saturated_polls, stats.kernel_dropped
        return changes

    def flooded(self) -> list[str]:
        """The links flooded now."""
        return [name for name, w in self._windows.items() if w.flood_since is not None]
