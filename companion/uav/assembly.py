"""The alpha waits for its formation (docs/equations.md, "Beyond the paper", "The alpha waits
for its formation"): a departure gate that hovers at the start of the route until the
formation has assembled, and a pace that slows the route while a follower nears the band's
edge (:class:`FormationPace`).

The paper's helicopter flies its route as soon as it is airborne. Trucks that start far away
(a field team parks them where it can) then chase a leader that moves away at 1.5 m/s while
they close at most ``max_speed - leader speed``: 120 m behind, that is 80 s before the band
is reached, and a leader at the trucks' own top speed is never caught. :class:`AssemblyGate`
holds the departure while any follower is out of the band, until every one has been in it
for ``settle_s`` together, or ``timeout_s`` after the wait began (the route is flown then,
assembled or not: a follower that never comes does not keep the helicopter in the air).

Pure: the node passes ``now`` and, for each follower it hears, whether it is in the band (or
how deep in it).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

__all__ = ["AssemblyGate", "FormationPace"]


class AssemblyGate:
    """Whether the departure is still held. ``timeout_s`` > 0: the longest wait (s);
    ``settle_s`` >= 0: how long every follower must have been in the band together."""

    def __init__(self, timeout_s: float, settle_s: float = 2.0) -> None:
        if not (math.isfinite(timeout_s) and timeout_s > 0):
            raise ValueError(f"timeout_s must be finite and > 0, got {timeout_s!r}")
        if not (math.isfinite(settle_s) and settle_s >= 0):
            raise ValueError(f"settle_s must be finite and >= 0, got {settle_s!r}")
        self.timeout_s = float(timeout_s)
        self.settle_s = float(settle_s)
        self._since: float | None = None
        self._together: float | None = None

    def hold(self, now: float, followers_in_band: Iterable[bool]) -> bool:
        """Whether to keep waiting at ``now`` (s). The first call starts the wait. No follower
        heard: nothing to wait for."""
        if self._since is None:
            self._since = now
        flags = list(followers_in_band)
        if not flags or now - self._since >= self.timeout_s:
            return False
        if not all(flags):
            self._together = None
            return True
        if self._together is None:
            self._together = now
        return now - self._together < self.settle_s


class FormationPace:
    """The pace (0..1) at which the alpha flies its route: how deep in the band its shallowest
    follower is (docs/equations.md, "Beyond the paper", "The alpha waits for its formation").

    The paper's alpha flies its route at the planned speed whatever its followers do; a truck
    on the outside of a turn, or one whose top speed is the leader's, falls out of the band
    behind it and never catches up. Here each follower's depth in the band sets the pace: how
    far inside the edge the alpha's motion carries it toward it is (eq 6, units of eq 5's
    ``r``; negative outside): the outer edge for a follower left behind, the inner one for a
    follower the alpha comes up on (the node works it out). A follower near the edge the
    motion takes it away from is not waited for: slowing down would push it further out (a
    truck at the rear that overshoots toward the stopping alpha). The pace is
    ``clip(min depth / full_depth, 0, 1)``, so the route is flown as planned while every
    follower is at least ``full_depth`` inside, slows as one nears an edge and stops while one
    is outside. The pace changes at most ``rate`` per second (the carrot's acceleration stays
    that of its profile times about ``rate * cruise``). A follower outside the band for longer
    than ``patience_s`` is left behind (not waited for) until it is back in the band: a truck
    that cannot come does not keep the helicopter in the air.

    Pure: the node passes ``now`` and the depths of the followers it hears, by system id.
    """

    def __init__(self, full_depth: float, rate: float, patience_s: float) -> None:
        for name, value in (("full_depth", full_depth), ("rate", rate),
                            ("patience_s", patience_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        self.full_depth = float(full_depth)
        self.rate = float(rate)
        self.patience_s = float(patience_s)
        self.pace = 1.0
        self._at: float | None = None
        self._out_since: dict[int, float] = {}

    def update(self, now: float, depths: Mapping[int, float]) -> float:
        """The pace at ``now`` (s) for the followers' ``depths`` (sysid -> depth); no follower
        counted: 1."""
        out = self._out_since
        for sid in list(out):
            if sid not in depths or depths[sid] >= 0.0:
                del out[sid]
        waited = []
        for sid, depth in depths.items():
            if depth < 0.0 and now - out.setdefault(sid, now) > self.patience_s:
                continue
            waited.append(depth)
        wanted = 1.0 if not waited else min(max(min(waited) / self.full_depth, 0.0), 1.0)
        step = self.rate * (now - self._at) if self._at is not None else math.inf
        self._at = now
        self.pace += min(max(wanted - self.pace, -step), step)
        return self.pace
