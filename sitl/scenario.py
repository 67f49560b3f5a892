"""Scenario files (``kind: scenario``): what a simulated mission consists of.

A scenario names the vehicles (each a daemon config from ``configs/fleet/`` plus a vehicle model
from ``configs/vehicles/`` and a start pose), the radio's impairments, the wind, the faults to
inject and the expectations the run must meet (``expect:``, see docs/metrics.md). Many identical
vehicles (the convoy's forty UAVs) come from one ``swarms:`` entry: a template daemon config
whose system id (and signing link id) is replaced per member, started on a ring.

Relative paths resolve against the scenario file. Errors name the file, line and field like every
other config (``companion.config``).
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import Field, model_validator

from companion.config.api import register_kind
from companion.config.types import (
    ConfigModel,
    ExistingFile,
    NonNegativeFloat,
    PositiveFloat,
    SysId,
    problems_from,
)
from companion.config.uav import FlightPlanConfig

Probability = Annotated[float, Field(ge=0.0, le=1.0)]
Vec2 = tuple[float, float]
Vec3 = tuple[float, float, float]


class VehicleEntry(ConfigModel):
    """One simulated vehicle and the companion daemon that drives it.

    ``flight_plan`` (a UAV only) replaces the daemon config's own plan for this mission, so one
    airframe config serves every rehearsal.
    """

    config: ExistingFile
    model: ExistingFile
    start: Vec2 | Vec3
    heading_deg: float = 0.0
    flight_plan: FlightPlanConfig | None = None


class SwarmEntry(ConfigModel):
    """``count`` vehicles from one template config, system ids ``first_sysid`` upward, started
    evenly on a circle of ``radius_m`` around ``center`` (ENU m), facing ``heading_deg``."""

    config: ExistingFile
    model: ExistingFile
    count: Annotated[int, Field(ge=1, le=200)]
    first_sysid: SysId
    center: Vec2
    radius_m: PositiveFloat
    heading_deg: float = 0.0

    @model_validator(mode="after")
    def _ids_fit(self) -> SwarmEntry:
        if self.first_sysid + self.count - 1 > 254:
            problems_from([(("count",), f"system ids {self.first_sysid}..."
                            f"{self.first_sysid + self.count - 1} exceed 254")])
        return self


class BurstConfig(ConfigModel):
    """Gilbert-Elliott interference bursts (sitl.radio)."""

    p_good_to_bad: Probability = 0.0
    p_bad_to_good: Probability = 1.0
    loss_in_good: Probability = 0.0
    loss_in_bad: Probability = 1.0


class RadioConfig(ConfigModel):
    """The field radio between companions: every directed link gets these impairments."""

    loss: Probability = 0.0
    latency_ms: NonNegativeFloat = 5.0
    jitter_ms: NonNegativeFloat = 2.0
    burst: BurstConfig = BurstConfig()
    max_range_m: PositiveFloat = 1000.0


class WindConfig(ConfigModel):
    """Wind at the helicopters: mean velocity of the air (ENU m/s) and gust strength."""

    mean_enu_mps: Vec3 = (0.0, 0.0, 0.0)
    gust_std_mps: Vec3 = (0.0, 0.0, 0.0)
    gust_tau_s: Vec3 = (3.0, 3.0, 1.0)


class FaultConfig(ConfigModel):
    """A fault injected at ``at_s`` for ``duration_s`` into vehicle ``sysid``.

    ``gps_glitch``: the GPS reports a position offset by ``offset_m`` (ENU) while claiming a good
    fix; ``silence``: the vehicle's companion sends nothing on the field bus; ``radio_loss``: all
    datagrams from and to it are lost; ``stop_dead``: the vehicle's drive fails (it stops);
    ``gps_loss``: its GPS reports no fix and stops updating the position.
    """

    type: Literal["gps_glitch", "silence", "radio_loss", "stop_dead", "gps_loss"]
    sysid: SysId
    at_s: NonNegativeFloat
    duration_s: PositiveFloat
    offset_m: Vec3 = (0.0, 0.0, 0.0)


class Expectation(ConfigModel):
    """One line of ``expect:``: ``metric op value`` (docs/metrics.md)."""

    metric: str
    op: Literal[">=", "<=", ">", "<", "==", "!="]
    value: float
    name: str | None = None


class ScenarioConfig(ConfigModel):
    """``kind: scenario``: a simulated mission."""

    kind: Literal["scenario"]
    name: str
    description: str = ""
    duration_s: PositiveFloat
    seed: int = 1
    physics_hz: Annotated[float, Field(ge=50, le=2000)] = 200.0
    tick_hz: Annotated[float, Field(ge=10, le=1000)] = 50.0
    record_hz: Annotated[float, Field(gt=0, le=100)] = 10.0
    vehicles: tuple[VehicleEntry, ...] = ()
    swarms: tuple[SwarmEntry, ...] = ()
    radio: RadioConfig = RadioConfig()
    wind: WindConfig = WindConfig()
    faults: tuple[FaultConfig, ...] = ()
    expect: tuple[Expectation, ...] = ()
    convoy_clearance_m: PositiveFloat | None = None

    @model_validator(mode="after")
    def _has_vehicles(self) -> ScenarioConfig:
        if not self.vehicles and not self.swarms:
            problems_from([(("vehicles",), "a scenario needs vehicles or swarms")])
        if self.physics_hz < self.tick_hz:
            problems_from([(("physics_hz",), f"must be >= tick_hz ({self.tick_hz:g})")])
        return self

    def start_poses(self) -> list[tuple[int, SwarmEntry | VehicleEntry, Vec3, float]]:
        """``(index, entry, start ENU, heading rad)`` of every swarm member, in order."""
        out: list[tuple[int, SwarmEntry | VehicleEntry, Vec3, float]] = []
        for s in self.swarms:
            for k in range(s.count):
                angle = 2.0 * math.pi * k / s.count
                x = s.center[0] + s.radius_m * math.cos(angle)
                y = s.center[1] + s.radius_m * math.sin(angle)
                out.append((k, s, (x, y, 0.0), math.radians(s.heading_deg)))
        return out


register_kind("scenario", ScenarioConfig)
