"""Shared helpers of the UGV tests: state records and a kinematic bicycle."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from companion.state import PeerState, VehicleState
from companion.ugv.drive import DriveCommand


def own_state(x: float, y: float, heading: float, t: float = 0.0, v=(0.0, 0.0)) -> VehicleState:
    return VehicleState(
        time=t,
        position=np.array([x, y, 0.0]),
        velocity=np.array([v[0], v[1], 0.0]),
        heading=heading,
        valid=True,
    )


def peer(sysid: int, x: float, y: float, t: float, v=(0.0, 0.0), heading: float = 0.0):
    return PeerState(
        sysid=sysid,
        position=np.array([x, y, 0.0]),
        velocity=np.array([v[0], v[1], 0.0]),
        heading=heading,
        sent_time=t,
        received_at=t,
    )


@dataclass
class Bicycle:
    """Kinematic bicycle about the rear axle; +steering turns clockwise (docs/architecture.md)."""

    x: float
    y: float
    heading: float
    wheelbase: float = 0.335
    speed: float = 0.0
    steer: float = 0.0
    speed_tau: float = 0.0  # first-order lag of speed to the command (0: instant)
    steer_rate: float = math.inf  # front-wheel slew limit, rad/s

    def step(self, cmd: DriveCommand, dt: float) -> None:
        target = float(cmd.speed_mps)
        if self.speed_tau > 0:
            self.speed += (target - self.speed) * (1.0 - math.exp(-dt / self.speed_tau))
        else:
            self.speed = target
        max_step = self.steer_rate * dt
        self.steer += min(max(float(cmd.steering_rad) - self.steer, -max_step), max_step)
        self.x += self.speed * math.cos(self.heading) * dt
        self.y += self.speed * math.sin(self.heading) * dt
        self.heading -= self.speed * math.tan(self.steer) / self.wheelbase * dt

    @property
    def xy(self) -> np.ndarray:
        return np.array([self.x, self.y])

    @property
    def velocity(self) -> tuple[float, float]:
        return self.speed * math.cos(self.heading), self.speed * math.sin(self.heading)

    def state(self, t: float) -> VehicleState:
        return own_state(self.x, self.y, self.heading, t, self.velocity)

    def as_peer(self, sysid: int, t: float) -> PeerState:
        return peer(sysid, self.x, self.y, t, self.velocity, self.heading)
