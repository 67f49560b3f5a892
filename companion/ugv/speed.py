"""Speed control of a truck driven through its ESC (RC_CHANNELS_OVERRIDE throttle).

A hobby ESC sets motor power, not speed: the same pulse gives a different speed uphill, on grass
or with a tired battery. So a commanded speed goes through a controller, as ArduPilot Rover's
does (CRUISE_SPEED / CRUISE_THROTTLE feed-forward plus ATC_SPEED_P / ATC_SPEED_I): the
feed-forward is the speed over the calibrated full-throttle speed, the PI term closes the loop on
the measured speed. Stopping from a roll is a brake pulse (reverse input while rolling forward
brakes a hobby ESC), softened as the truck slows so that the ESC does not run on into reverse
before the next speed measurement arrives; standing still is neutral; backing up (a small
correction behind the truck, companion.ugv.drive) is the forward law mirrored, from a stand.
Pure: ``dt`` and the measured speed (signed, along the heading) are passed in.
"""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True, slots=True)
class SpeedControlParams:
    """``full_throttle_speed_mps``: speed at full forward throttle on flat ground (calibrate);
    ``kp`` throttle fraction per m/s of error, ``ki`` per m/s per second, ``integral_limit`` the
    largest integral share; ``brake_fraction`` of the reverse range used to brake;
    ``stopped_mps`` below which the truck counts as standing, ``brake_ramp_mps`` the speed
    below which the brake eases off linearly; ``esc_deadband_us`` the ESC's
    neutral band either side of neutral (the output starts just outside it)."""

    full_throttle_speed_mps: float = 10.0
    kp: float = 0.05
    ki: float = 0.05
    integral_limit: float = 0.15
    brake_fraction: float = 1.0
    stopped_mps: float = 0.3
    brake_ramp_mps: float = 1.5
    esc_deadband_us: float = 25.0

    def __post_init__(self) -> None:
        if not self.full_throttle_speed_mps > 0:
            raise ValueError("full_throttle_speed_mps must be > 0")
        for name in ("kp", "ki", "integral_limit", "stopped_mps", "brake_ramp_mps",
                     "esc_deadband_us"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0")
        if not 0 < self.brake_fraction <= 1:
            raise ValueError("brake_fraction must be in (0, 1]")


class SpeedControl:
    """Desired speed (m/s, negative backing up) -> throttle fraction in [-1, 1].

    Forward: feed-forward plus PI, in [0, 1]. Zero, or backing asked while still rolling
    forward: the brake (a reverse fraction, eased as the truck slows) until it stands, then
    neutral. Backing from a stand: the same law mirrored, in [-1, 0] (the ESC reverses at
    once, as the E-Maxx model's ``reverse_requires_neutral: false`` says; a Traxxas double tap
    would need a neutral pulse first, not modelled here)."""

    def __init__(self, params: SpeedControlParams) -> None:
        self.params = params
        self.integral = 0.0

    def reset(self) -> None:
        self.integral = 0.0

    def update(self, desired_mps: float, measured_mps: float, dt: float) -> float:
        p = self.params
        if not (math.isfinite(desired_mps) and math.isfinite(measured_mps)):
            self.integral = 0.0
            return 0.0
        if desired_mps == 0.0 or (desired_mps < 0.0 and measured_mps > p.stopped_mps):
            self.integral = 0.0
            if measured_mps <= p.stopped_mps:
                return 0.0
            ease = 1.0 if p.brake_ramp_mps <= 0 else min(1.0, measured_mps / p.brake_ramp_mps)
            return -p.brake_fraction * ease
        if (desired_mps > 0.0) != (self.integral >= 0.0) and self.integral:
            self.integral = 0.0
        error = desired_mps - measured_mps
        if dt > 0:
            limit = p.integral_limit
            self.integral = min(limit, max(-limit, self.integral + p.ki * error * dt))
        fraction = desired_mps / p.full_throttle_speed_mps + p.kp * error + self.integral
        if desired_mps > 0.0:
            return min(1.0, max(0.0, fraction))
        return min(0.0, max(-1.0, fraction))


def throttle_pulse(fraction: float, esc: tuple[float, float, float], deadband_us: float) -> int:
    """Throttle fraction in [-1, 1] -> ESC pulse (us), eq 17 about the neutral, with a non-zero
    fraction starting just outside the ESC's neutral band so small commands still move."""
    lo, mid, hi = (float(v) for v in esc)
    a = min(1.0, max(-1.0, float(fraction)))
    if a == 0.0:
        return int(round(mid))
    span = (hi - mid) if a > 0 else (mid - lo)
    start = min(deadband_us, span)
    return int(round(mid + math.copysign(start + (span - start) * abs(a), a)))
