"""Throttle: a constant value in flight, linear ramps at start-up and shut-down (paper section 3:
"throttle ... is output as a constant value throughout the helicopter's navigation routines ...
startup and shutdown routines ... utilize a linear throttle increase/decrease to transition the
throttle between zero and the constant value used during flight").

All values are pulse widths in microseconds; every method is a pure function of ``now`` and the
ramp's start time.
"""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["ThrottleRamp"]


@dataclass(frozen=True)
class ThrottleRamp:
    """``idle_us`` (motor off) -> ``flight_us`` in ``spool_up_s``; back in ``spool_down_s``."""

    idle_us: float = 1000.0
    flight_us: float = 1750.0
    spool_up_s: float = 10.0
    spool_down_s: float = 5.0

    def __post_init__(self) -> None:
        if not self.flight_us > self.idle_us:
            raise ValueError(f"throttle flight_us {self.flight_us} must exceed idle_us "
                             f"{self.idle_us}")
        if not (self.spool_up_s > 0 and self.spool_down_s > 0):
            raise ValueError("throttle ramps need positive lengths")

    @property
    def span_us(self) -> float:
        return self.flight_us - self.idle_us

    def up(self, now: float, start: float) -> float:
        """Start-up ramp: ``idle_us`` at ``start``, linear, ``flight_us`` from
        ``start + spool_up_s`` on."""
        f = min(1.0, max(0.0, (now - start) / self.spool_up_s))
        return self.idle_us + self.span_us * f

    def up_complete(self, now: float, start: float) -> bool:
        return now - start >= self.spool_up_s

    def down(self, now: float, start: float, from_us: float | None = None) -> float:
        """Shut-down ramp from ``from_us`` (default ``flight_us``) at ``start`` to ``idle_us``, at
        the slope that takes ``spool_down_s`` from ``flight_us`` (a ramp started part way up
        takes proportionally less)."""
        top = self.flight_us if from_us is None else min(self.flight_us, max(self.idle_us, from_us))
        slope = self.span_us / self.spool_down_s
        return max(self.idle_us, top - slope * max(0.0, now - start))

    def down_duration(self, from_us: float | None = None) -> float:
        top = self.flight_us if from_us is None else min(self.flight_us, max(self.idle_us, from_us))
        return (top - self.idle_us) / self.span_us * self.spool_down_s

    def down_complete(self, now: float, start: float, from_us: float | None = None) -> bool:
        return now - start >= self.down_duration(from_us)
