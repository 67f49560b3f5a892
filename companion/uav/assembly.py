"""The alpha's departure gate: hover at the start of the route until the formation has
assembled (docs/equations.md, "Beyond the paper", "The alpha waits for its formation").

The paper's helicopter flies its route as soon as it is airborne. Trucks that start far away
(a field team parks them where it can) then chase a leader that moves away at 1.5 m/s while
they close at most ``max_speed - leader speed``: 120 m behind, that is 80 s before the band
is reached, and a leader at the trucks' own top speed is never caught. :class:`AssemblyGate`
holds the departure while any follower is out of the band, until every one has been in it
for ``settle_s`` together, or ``timeout_s`` after the wait began (the route is flown then,
assembled or not: a follower that never comes does not keep the helicopter in the air).

Pure: the node passes ``now`` and, for each follower it hears, whether it is in the band.
"""

from __future__ import annotations

import math
from collections.abc import Iterable

__all__ = ["AssemblyGate"]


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
