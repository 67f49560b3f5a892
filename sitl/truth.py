"""The true state of a simulated vehicle, as its physics model knows it.

Sensors (``sitl.sensors``) read it and add their errors; the autopilot emulation reports what the
sensors say, never the truth itself. Frames follow docs/equations.md: ENU metres, heading CCW
from east.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def _zeros3() -> np.ndarray:
    return np.zeros(3)


@dataclass(slots=True)
class Truth:
    """Ground-truth kinematic state of one vehicle."""

    position: np.ndarray = field(default_factory=_zeros3)
    velocity: np.ndarray = field(default_factory=_zeros3)
    acceleration: np.ndarray = field(default_factory=_zeros3)
    roll: float = 0.0
    pitch: float = 0.0
    heading: float = 0.0
    angular_rate: np.ndarray = field(default_factory=_zeros3)
    on_ground: bool = True
    crashed: bool = False
    rotor_rpm: float = 0.0
    speed: float = 0.0
