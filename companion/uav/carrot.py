"""The carrot's speed along one leg of a flight plan: a trapezoid (accelerate, cruise,
decelerate) from the speed the leg starts at to the speed it must end at.

The hover target of a leg (:class:`companion.uav.flight.FlightStateMachine`, with
``cruise_speed_mps``) is a carrot moving from the leg's start to its waypoint, its velocity fed
forward to the heli's controllers and, through the heli's own velocity, broadcast to the
formation (FORMATION's velocity, the trucks' feed-forward). A carrot at constant speed starts
and stops in one instant: the heli and every follower behind it are asked for an infinite
acceleration; a truck at the rear of the ring, 1 m from the band's inner edge, overshoots it
when the heli stops over the last waypoint and loops round to get back (docs/equations.md,
"Beyond the paper", "The leader's carrot"). :class:`SpeedProfile` limits the carrot's
acceleration to ``accel``; :func:`corner_speed` is the speed it may keep through a waypoint it
flies past. Pure: plain floats in, plain floats out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import cached_property

__all__ = ["SpeedProfile", "corner_speed"]


def corner_speed(
    cruise: float, accel: float, incoming: tuple[float, float, float],
    outgoing: tuple[float, float, float],
) -> float:
    """The carrot's speed at a waypoint it flies past without holding (m/s): ``cruise`` times
    the cosine of the turn between the ``incoming`` and ``outgoing`` leg vectors (ENU m), 0 for
    a turn of 90 degrees or more, and no faster than the outgoing leg can stop from at
    ``accel`` (``sqrt(2 accel L)``), so a short leg that ends in a stop can."""
    a = math.sqrt(sum(c * c for c in incoming))
    b = math.sqrt(sum(c * c for c in outgoing))
    if a <= 1e-9 or b <= 1e-9:
        return 0.0
    cos = sum(p * q for p, q in zip(incoming, outgoing, strict=True)) / (a * b)
    return min(cruise * max(0.0, cos), math.sqrt(2.0 * accel * b))


@dataclass(frozen=True)
class SpeedProfile:
    """Distance and speed along a leg of ``length`` m over time since the leg began: from
    ``v_start`` up (or down) to at most ``cruise`` at ``accel`` m/s^2, and down to ``v_end`` at
    the waypoint (every speed in m/s; ``accel`` None: ``cruise`` throughout, the speeds at the
    ends ignored). A leg too short to reach ``cruise`` peaks lower; one too short to change
    from ``v_start`` to ``v_end`` at ``accel`` does it at the rate the length needs."""

    length: float
    cruise: float
    accel: float | None = None
    v_start: float = 0.0
    v_end: float = 0.0

    def __post_init__(self) -> None:
        if not (self.length >= 0 and self.cruise > 0):
            raise ValueError(f"a leg needs length >= 0 and cruise > 0, got {self!r}")
        if self.accel is not None and not self.accel > 0:
            raise ValueError(f"accel must be > 0 (or None), got {self.accel!r}")
        for name in ("v_start", "v_end"):
            if not 0 <= getattr(self, name) <= self.cruise:
                raise ValueError(f"{name} must be in [0, cruise], got {getattr(self, name)!r}")

    @cached_property
    def _phases(self) -> tuple[float, float, float, float, float]:
        """``(peak, rate up, rate down, t_up, t_cruise)`` of the trapezoid (``length > 0``)."""
        v0, v1, length = self.v_start, self.v_end, self.length
        a = self.accel
        assert a is not None
        peak = math.sqrt(a * length + 0.5 * (v0 * v0 + v1 * v1))
        if peak >= max(v0, v1):
            peak, up, down = min(self.cruise, peak), a, a
        else:  # v_start to v_end does not fit the length at accel: one ramp at the rate it needs
            peak = max(v0, v1)
            rate = abs(v0 * v0 - v1 * v1) / (2.0 * length)
            up, down = (a, rate) if v0 > v1 else (rate, a)
        d_up = (peak * peak - v0 * v0) / (2.0 * up)
        d_down = (peak * peak - v1 * v1) / (2.0 * down)
        t_cruise = max(0.0, length - d_up - d_down) / peak
        return peak, up, down, (peak - v0) / up, t_cruise

    @property
    def duration(self) -> float:
        """Seconds from the leg's start until the carrot is at the waypoint."""
        if self.accel is None:
            return self.length / self.cruise
        if self.length <= 0:
            return 0.0
        peak, _, down, t_up, t_cruise = self._phases
        return t_up + t_cruise + (peak - self.v_end) / down

    def at(self, t: float) -> tuple[float, float]:
        """``(distance along the leg, speed)`` ``t`` s after the leg began (before: the start;
        after :attr:`duration`: the waypoint, at rest)."""
        if t <= 0:
            return 0.0, (self.cruise if self.accel is None else self.v_start)
        if t >= self.duration:
            return self.length, 0.0
        if self.accel is None:
            return self.cruise * t, self.cruise
        peak, up, down, t_up, t_cruise = self._phases
        v0 = self.v_start
        if t < t_up:
            return v0 * t + 0.5 * up * t * t, v0 + up * t
        d_up = (peak * peak - v0 * v0) / (2.0 * up)
        if t < t_up + t_cruise:
            return d_up + peak * (t - t_up), peak
        tau = t - t_up - t_cruise
        s = d_up + peak * t_cruise + peak * tau - 0.5 * down * tau * tau
        return min(s, self.length), max(peak - down * tau, 0.0)
