"""Plain state records shared by the cores, the links and the simulator.

Every position is local ENU in metres around the field origin (x east, y north, z up); every
heading is radians counter-clockwise from east (docs/equations.md, "Frames and units"). MAVLink
units (lat/lon, NED, centi-degrees clockwise from north) are converted in ``companion.link`` only.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np


def _zeros3() -> np.ndarray:
    return np.zeros(3)


@dataclass(slots=True)
class VehicleState:
    """What a companion knows of its own vehicle, from its autopilot's telemetry.

    ``h_acc``: the GPS receiver's reported 1-sigma horizontal accuracy (m, GPS_RAW_INT
    ``h_acc``; NaN when it reports none).
    """

    time: float = 0.0
    position: np.ndarray = field(default_factory=_zeros3)
    velocity: np.ndarray = field(default_factory=_zeros3)
    acceleration: np.ndarray = field(default_factory=_zeros3)
    heading: float = 0.0
    roll: float = 0.0
    pitch: float = 0.0
    angular_rate: np.ndarray = field(default_factory=_zeros3)
    armed: bool = False
    mode: str = ""
    valid: bool = False
    h_acc: float = math.nan


@dataclass(slots=True)
class PeerState:
    """The latest broadcast of another vehicle on the field bus.

    ``h_acc``: the horizontal accuracy the peer's GPS reports (m, 1-sigma; from the GPS_RAW_INT
    it relays on the bus, :meth:`companion.link.peers.PeerTable.set_accuracy`; NaN: unknown).
    """

    sysid: int
    position: np.ndarray
    velocity: np.ndarray
    heading: float
    sent_time: float
    received_at: float
    h_acc: float = math.nan

    def age(self, now: float) -> float:
        return now - self.received_at
