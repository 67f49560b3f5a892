"""The formation heading a follower steers by: held and rate-limited (docs/equations.md,
"Beyond the paper", "Held heading").

``phi`` (rad CCW from east, "Frames and units") normally comes in the leader's FORMATION
broadcast. When the broadcast goes stale while the leader's own position is still fresh (a
radio burst that drops the formation but lets a position through, a leader that broadcasts
none), the paper-era follower fell back to the leader's ground track or yaw at once. Those can
differ from the broadcast phi by up to 180 degrees (a helicopter on the ground points anywhere;
a hovering one's track is noise), so the ring jumped round under the followers and came back
a second later. :class:`HeadingHold` keeps the last broadcast phi for ``hold_s`` instead, then
turns to the fallback, and limits every change of its output to ``rate`` rad/s, so neither the
hold's end nor the broadcast's return is a jump.

Pure (the caller passes ``now``); one instance per follower and leader. It is the same for any
follower: the UGV core uses it for the trucks, and a UAV beta can use it for its ring
(``companion.nodes.uav_guided``): feed it the fresh broadcast heading (or None) and a fallback
heading every step, and steer by what it returns.
"""

from __future__ import annotations

import math

from companion.angles import wrap_pi

__all__ = ["HeadingHold", "TurnRate", "turn_toward"]


def turn_toward(current: float, wanted: float, max_step: float) -> float:
    """``current`` turned toward ``wanted`` by at most ``max_step`` rad the short way round;
    the result wrapped to ``[-pi, pi)`` (:func:`companion.angles.wrap_pi`)."""
    step = wrap_pi(wanted - current)
    step = min(max_step, max(-max_step, step))
    return wrap_pi(current + step)


class HeadingHold:
    """The heading to steer by, from a broadcast heading that may go stale and a fallback.

    ``rate``: the fastest turn of the output (rad/s, > 0). ``hold_s``: how long the last
    broadcast heading stays the target after the broadcast went stale (s, >= 0); after that
    the target is the fallback. The first output is its target as it is (nothing to turn from).
    """

    def __init__(self, rate: float, hold_s: float) -> None:
        if not (math.isfinite(rate) and rate > 0):
            raise ValueError(f"rate must be finite and > 0, got {rate!r}")
        if not (math.isfinite(hold_s) and hold_s >= 0):
            raise ValueError(f"hold_s must be finite and >= 0, got {hold_s!r}")
        self.rate = float(rate)
        self.hold_s = float(hold_s)
        self.heading: float | None = None
        self._at = 0.0
        self._broadcast: float | None = None
        self._broadcast_at = 0.0

    @property
    def broadcast(self) -> float | None:
        """The last broadcast heading seen (None before the first)."""
        return self._broadcast

    def holding(self, now: float) -> bool:
        """Whether a stale broadcast heading is still the target at ``now``."""
        return self._broadcast is not None and now - self._broadcast_at <= self.hold_s

    def update(self, now: float, broadcast: float | None, fallback: float | None) -> float | None:
        """The heading at ``now`` (s): toward ``broadcast`` when given (fresh), else toward the
        last broadcast while it is held, else toward ``fallback``; None when there is no target
        at all (nothing broadcast and no fallback). Non-finite inputs count as not given."""
        if broadcast is not None and math.isfinite(broadcast):
            self._broadcast, self._broadcast_at = float(broadcast), now
            target: float | None = self._broadcast
        elif self.holding(now):
            target = self._broadcast
        elif fallback is not None and math.isfinite(fallback):
            target = float(fallback)
        else:
            target = None
        if target is None:
            return self.heading
        if self.heading is None:
            self.heading = wrap_pi(target)
        else:
            self.heading = turn_toward(self.heading, target, self.rate * max(0.0, now - self._at))
        self._at = now
        return self.heading

    def reset(self) -> None:
        """Forget everything (the leader was lost: the next target is taken as it is)."""
        self.heading = None
        self._broadcast = None


class TurnRate:
    """The turn rate (rad/s, CCW positive) of a heading sampled at the caller's steps: the
    wrapped change over the time since the last sample, low-passed with time constant ``tau_s``
    (a heading broadcast at a few hertz and held between broadcasts changes in steps) and
    limited to ``max_rate``. The first sample gives 0."""

    def __init__(self, tau_s: float, max_rate: float) -> None:
        if not (math.isfinite(tau_s) and tau_s > 0):
            raise ValueError(f"tau_s must be finite and > 0, got {tau_s!r}")
        if not (math.isfinite(max_rate) and max_rate > 0):
            raise ValueError(f"max_rate must be finite and > 0, got {max_rate!r}")
        self.tau_s = float(tau_s)
        self.max_rate = float(max_rate)
        self.rate = 0.0
        self._heading: float | None = None
        self._at = 0.0

    def update(self, now: float, heading: float) -> float:
        """The rate at ``now`` after the heading ``heading`` (rad)."""
        if self._heading is not None:
            dt = now - self._at
            if dt <= 0:
                return self.rate
            raw = wrap_pi(heading - self._heading) / dt
            raw = min(self.max_rate, max(-self.max_rate, raw))
            self.rate += dt / (self.tau_s + dt) * (raw - self.rate)
        self._heading, self._at = float(heading), now
        return self.rate

    def reset(self) -> None:
        """Forget the heading (the next sample starts again from rate 0)."""
        self.rate = 0.0
        self._heading = None
