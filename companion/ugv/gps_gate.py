"""The GPS plausibility gate of a truck: which of its own fixes it may steer by (pure).

A fix is checked against a *reference*: the truck's position dead-reckoned with the velocity its
autopilot reports (the receiver's Doppler velocity, which a multipath jump or a held offset of
the position leaves alone) and pulled toward each accepted fix with time constant ``tau_s``. A
fix farther than ``margin`` from the reference is rejected. The margin is fixed: it never grows
with the time since the last accepted fix, so a position held at a constant offset stays
rejected however long it is held (a gate whose reach grew at a top speed took a 10 m offset
after 0.5 s). The pull lets the reference follow the receiver's own slow wander; a drift of the
position faster than ``margin / tau_s`` leaves it and is rejected from then on.

Recovery from a real jump (the autopilot re-anchoring its position, a receiver re-converging):
the rejected fixes form a *candidate* track, anchored at the first of them and dead-reckoned with
the same velocity (never pulled toward the fixes, so a drift leaves it too); every new fix
within ``margin`` of it keeps it, any other starts a new one. When a new fix still agrees with a
candidate ``confirm_s`` after it started (a stale fix seen again does not count), the candidate
becomes the reference. A fake position held steady for longer than ``confirm_s`` is therefore taken,
and a spoofer that moves position and velocity together is not detected: docs/failsafes.md
says what is and is not defended. Positions and velocities are plain ``(x, y)`` tuples (ENU m,
m/s); times are seconds of the caller's clock.
"""

from __future__ import annotations

import math

__all__ = ["GpsGate"]

Point = tuple[float, float]


class GpsGate:
    """Accepts or rejects each own fix; see the module docstring.

    ``margin`` (m) > 0, ``tau_s`` (s) > 0 the reference's pull toward accepted fixes,
    ``confirm_s`` (s) >= 0 how long a new track must hold before it is taken.
    """

    def __init__(self, margin: float, tau_s: float, confirm_s: float) -> None:
        for name, value, low in (("margin", margin, 0.0), ("tau_s", tau_s, 0.0)):
            if not (math.isfinite(value) and value > low):
                raise ValueError(f"{name} must be finite and > 0, got {value!r}")
        if not (math.isfinite(confirm_s) and confirm_s >= 0):
            raise ValueError(f"confirm_s must be finite and >= 0, got {confirm_s!r}")
        self.margin = float(margin)
        self.tau_s = float(tau_s)
        self.confirm_s = float(confirm_s)
        self.ref: Point | None = None
        self._at = 0.0
        self.accepted_at = -math.inf
        self._cand: Point | None = None
        self._cand_since = 0.0
        self._last_fix_time: float | None = None
        self.rejected = 0
        self.reacquired = 0

    def check(self, now: float, p: Point, velocity: Point, fix_time: float) -> bool:
        """Whether fix ``p`` (taken at ``fix_time``) may be used at ``now``; ``velocity`` is the
        truck's reported velocity, which carries the reference (and a candidate) forward."""
        new_fix = fix_time != self._last_fix_time
        self._last_fix_time = fix_time
        if self.ref is None:
            self._accept(now, p)
            return True
        dt = max(now - self._at, 0.0)
        self._at = now
        vx, vy = velocity
        rx, ry = self.ref[0] + vx * dt, self.ref[1] + vy * dt
        if math.hypot(p[0] - rx, p[1] - ry) <= self.margin:
            k = min(1.0, dt / self.tau_s)
            self.ref = (rx + k * (p[0] - rx), ry + k * (p[1] - ry))
            self.accepted_at = now
            self._cand = None
            return True
        self.ref = (rx, ry)
        cand = self._cand
        if cand is not None:
            cand = (cand[0] + vx * dt, cand[1] + vy * dt)
            self._cand = cand
        if not new_fix:
            return False
        self.rejected += 1
        if cand is not None and math.hypot(p[0] - cand[0], p[1] - cand[1]) <= self.margin:
            if now - self._cand_since >= self.confirm_s:
                self.reacquired += 1
                self._accept(now, p)
                return True
            return False
        self._cand, self._cand_since = p, now
        return False

    def dead_reckoned(self, now: float, limit: float) -> Point | None:
        """The reference (carried forward by the velocity at every :meth:`check`) while the last
        accepted fix is at most ``limit`` s old, else None (the truck then holds)."""
        if self.ref is None or now - self.accepted_at > limit:
            return None
        return self.ref

    def _accept(self, now: float, p: Point) -> None:
        self.ref, self._at, self.accepted_at = p, now, now
        self._cand = None
