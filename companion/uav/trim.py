"""The collective trim: the hover collective the controller finds for itself (an addition to the
paper's section 3.2 table, docs/equations.md "Beyond the paper").

The collective table's output is an offset from the companion's configured hover trim (the swash
servos' ``neutral``). On a heli that hovers elsewhere (a payload, a battery, density altitude,
a blade pitch set a degree off) the table alone leaves a steady altitude error of ~1.9 m per
degree; the position integrator of :mod:`companion.uav.hover` shifts its input, but no shift of
a saturated input raises its output: the Maxi Joker table gives at most ~1.4 deg above the trim,
so a heli needing 1.5 deg more stays on its pad in TAKEOFF for ever. This trim acts on the
output instead, ``collective = table(...) + c``, in normalized collective units:

- tracking (``track``): while the altitude error is outside ``zone_m`` and the heli is not
  on its way to the target (slower than ``still_mps`` vertically: standing off it, or on the
  pad in TAKEOFF under a collective the table cannot raise; or moving away from it: a light
  heli the table cannot stop climbing), ``dc/dt = rate_per_s * sign(e)``; inside the zone it
  holds (the position integrator finishes), so the nominal flight, whose error stays inside,
  is not changed;
- sinking (``sink``, the landing fallback of :mod:`companion.uav.flight`): ``dc/dt =
  -sink_rate_per_s * clip((v_up + s) / s, -1, 1)`` drives the vertical speed to ``-s`` whatever
  the table and the trim's limit say, so a heli that floats above its landing target comes down
  at a slow rate;
- anti-windup: ``c`` never moves further in the direction the command is already saturated
  (above the collective cap or +1, below -1), and tracking keeps ``|c| <= limit``.

``rate_per_s = 0`` turns tracking off (the paper's tables); the sink runs only when asked.
Pure: the step ``dt`` is passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["CollectiveTrim", "TrimGains"]


@dataclass(frozen=True)
class TrimGains:
    """Gains of :class:`CollectiveTrim` (module docstring); the defaults turn tracking off."""

    rate_per_s: float = 0.0
    zone_m: float = 1.0
    limit: float = 0.4
    still_mps: float = 0.2
    sink_rate_per_s: float = 0.05

    def __post_init__(self) -> None:
        for name in ("rate_per_s", "zone_m", "limit", "still_mps", "sink_rate_per_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"collective trim {name} must be finite and >= 0, got {value}")
        if self.limit > 1.0:
            raise ValueError(f"collective trim limit must be <= 1, got {self.limit}")


class CollectiveTrim:
    """The trim's state ``value`` (normalized collective added to the table's output)."""

    def __init__(self, gains: TrimGains | None = None) -> None:
        self.gains = gains or TrimGains()
        self.value = 0.0

    def reset(self) -> None:
        self.value = 0.0

    def _move(self, step: float, command: float, ceiling: float, low: float, high: float) -> None:
        """Add ``step`` unless ``command`` (table + trim) is saturated in its direction."""
        if (step > 0.0 and command >= min(1.0, ceiling)) or (step < 0.0 and command <= -1.0):
            return
        self.value = min(high, max(low, self.value + step))

    def track(self, dt: float, error_up: float, v_up: float, command: float,
              ceiling: float = 1.0) -> None:
        """Tracking by ``dt`` on the altitude error ``error_up`` (target - height, m) at the
        vertical speed ``v_up`` (m/s); ``command`` is the collective with the current trim,
        ``ceiling`` the cap the core will apply."""
        g = self.gains
        if g.rate_per_s <= 0.0 or abs(error_up) <= g.zone_m:
            return
        if abs(v_up) >= g.still_mps and v_up * error_up > 0.0:
            return  # on its way to the target: no wind-up in a transit
        step = math.copysign(g.rate_per_s * dt, error_up)
        self._move(step, command, ceiling, -g.limit, g.limit)

    def sink(self, dt: float, v_up: float, sink_mps: float, command: float) -> None:
        """Sinking by ``dt`` toward ``v_up = -sink_mps`` (module docstring); unlimited but for
        the anti-windup (the command stays within [-1, 1])."""
        g = self.gains
        if sink_mps <= 0.0:
            raise ValueError(f"sink rate must be positive, got {sink_mps}")
        rel = min(1.0, max(-1.0, (v_up + sink_mps) / sink_mps))
        self._move(-g.sink_rate_per_s * dt * rel, command, 1.0, -2.0, 2.0)
