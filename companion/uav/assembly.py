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
from collections import deque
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
    """The pace (0..1) at which the alpha flies its route, from how deep in the band its
    followers are and how fast they near its edge (docs/equations.md, "Beyond the paper", "The
    alpha flies at its formation's pace").

    The paper's alpha flies its route at the planned speed whatever its followers do; a truck
    on the outside of a turn, or one whose top speed is the leader's, falls out of the band
    behind it and never catches up. Here each follower's depth in the band sets the pace: how
    far inside the edge the formation's motion carries it toward it is (eq 6, units of eq 5's
    ``r``; negative outside), ``inner`` telling which edge that is (the node works both out). A
    follower near the edge the motion takes it away from is not waited for: slowing down would
    push it further out (a truck at the rear that overshoots toward the stopping alpha). The
    depth is predicted ``lookahead_s`` ahead from its change over the last ``lookahead_s``
    (only a follower nearing its edge is predicted shallower), and the pace is
    ``clip(min predicted depth / full_depth, 0, 1)``: the route is flown as planned while every
    follower is, and stays, at least ``full_depth`` inside; it slows as one nears its edge and
    stops while one is outside. A follower standing near an edge (crowded there by its
    neighbours, which slowing would not change) costs little; one that closes on it at 1 per
    second slows the route a second ahead. The pace changes at most ``rate`` per second. A
    follower outside the band for longer than ``patience_s`` is left behind (not waited for)
    until it is back in the band: a truck that cannot come does not keep the helicopter in the
    air.

    Pure: the node passes ``now`` and, by system id, each follower's ``(inner, depth)``.
    """

    def __init__(self, full_depth: float, rate: float, patience_s: float,
                 lookahead_s: float = 1.0) -> None:
        for name, value in (("full_depth", full_depth), ("rate", rate),
                            ("patience_s", patience_s), ("lookahead_s", lookahead_s)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        self.full_depth = float(full_depth)
        self.rate = float(rate)
        self.patience_s = float(patience_s)
        self.lookahead_s = float(lookahead_s)
        self.pace = 1.0
        self._at: float | None = None
        self._out_since: dict[int, float] = {}
        self._history: dict[int, deque[tuple[float, bool, float]]] = {}

    def update(self, now: float, followers: Mapping[int, tuple[bool, float]]) -> float:
        """The pace at ``now`` (s) for the followers' ``(inner, depth)`` by sysid; no follower
        counted: 1."""
        out = self._out_since
        for sid in list(out):
            if sid not in followers or followers[sid][1] >= 0.0:
                del out[sid]
        for sid in list(self._history):
            if sid not in followers:
                del self._history[sid]
        waited = []
        for sid, (inner, depth) in followers.items():
            predicted = self._predict(sid, now, inner, depth)
            if depth < 0.0 and now - out.setdefault(sid, now) > self.patience_s:
                continue
            waited.append(predicted)
        wanted = 1.0 if not waited else min(max(min(waited) / self.full_depth, 0.0), 1.0)
        step = self.rate * (now - self._at) if self._at is not None else math.inf
        self._at = now
        self.pace += min(max(wanted - self.pace, -step), step)
        return self.pace

    def _predict(self, sid: int, now: float, inner: bool, depth: float) -> float:
        """``depth`` less its fall over the last ``lookahead_s`` (a rise is not credited); the
        history restarts when the follower's edge changes."""
        hist = self._history.setdefault(sid, deque())
        if hist and hist[-1][1] != inner:
            hist.clear()
        hist.append((now, inner, depth))
        while now - hist[0][0] > self.lookahead_s:
            hist.popleft()
        then, _, before = hist[0]
        span = now - then
        if span < 0.5 * self.lookahead_s:
            return depth
        return depth + min(depth - before, 0.0) * self.lookahead_s / span
