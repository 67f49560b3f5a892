"""``kind: uav``: the UAV companion daemon (an RC helicopter with a 120-degree CCPM swashplate).

Role ``alpha`` is the formation centre: it flies ``flight_plan`` with the fuzzy hover
controllers (``rule_bases``) and broadcasts its position and ``formation``. Role ``beta``
surrounds its ``leader`` (the convoy lead). Servo channels follow ``docs/architecture.md``:
1, 2, 3 swash servos in azimuth order, 4 tail, 8 throttle.

``control`` says who flies the airframe: ``fuzzy`` (default) the companion itself, with the
paper's fuzzy controllers on RC overrides (``throttle`` and ``rule_bases`` required); ``guided``
the vehicle's own autopilot in GUIDED (a position-controlled UAV, ArduCopter class), the companion
sending velocity setpoints tuned by ``guided`` (``companion.nodes.uav_guided``; ``airframe``,
``swash``, ``throttle`` and ``rule_bases`` are not used).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import Field, model_validator

from companion.config.api import register_kind
from companion.config.common import DaemonConfig, LeaderConfig, PwmRange
from companion.config.formation import FormationRef
from companion.config.types import (
    Channel,
    ConfigModel,
    ExistingFile,
    NonNegativeFloat,
    PositiveFloat,
    PulseUs,
    problems_from,
)

SERVO_NAMES = ("swash1", "swash2", "swash3", "tail", "throttle")


class ServoConfig(PwmRange):
    """One servo output: RC channel, pulse widths (``min < neutral < max``, us), direction."""

    channel: Channel
    reversed: bool = False


class ServosConfig(ConfigModel):
    """``airframe.servos:``: the five outputs of the helicopter."""

    swash1: ServoConfig = ServoConfig(channel=1)
    swash2: ServoConfig = ServoConfig(channel=2)
    swash3: ServoConfig = ServoConfig(channel=3)
    tail: ServoConfig = ServoConfig(channel=4)
    throttle: ServoConfig = ServoConfig(channel=8)

    @model_validator(mode="after")
    def _unique_channels(self) -> ServosConfig:
        owner: dict[int, str] = {}
        checks = []
        for name in SERVO_NAMES:
            channel = getattr(self, name).channel
            if channel in owner:
                checks.append(
                    ((name, "channel"), f"channel {channel} is already used by {owner[channel]}")
                )
            owner.setdefault(channel, name)
        problems_from(checks)
        return self


class AirframeConfig(ConfigModel):
    """``airframe:``: servo outputs."""

    servos: ServosConfig = ServosConfig()


class SwashConfig(ConfigModel):
    """``swash:``: servo azimuths in degrees, clockwise from the nose seen from above."""

    azimuths_deg: tuple[float, float, float] = (0.0, 120.0, 240.0)

    @model_validator(mode="after")
    def _azimuths(self) -> SwashConfig:
        checks = []
        for index, azimuth in enumerate(self.azimuths_deg):
            if not 0 <= azimuth < 360:
                checks.append((("azimuths_deg", index), f"must be in [0, 360) (got {azimuth:g})"))
            elif azimuth in self.azimuths_deg[:index]:
                checks.append((("azimuths_deg", index), f"{azimuth:g} is given twice"))
        problems_from(checks)
        return self


class ThrottleConfig(ConfigModel):
    """``throttle:``: ESC/governor pulse widths (us) and spool ramp times (s).

    ``flight`` is the head-speed setting in the air, ``idle`` the pulse on the ground; the ramp
    from idle to flight takes ``ramp_up_s`` and back ``ramp_down_s``.
    """

    flight: PulseUs
    idle: PulseUs = 1000
    ramp_up_s: PositiveFloat = 10.0
    ramp_down_s: PositiveFloat = 5.0

    @model_validator(mode="after")
    def _order(self) -> ThrottleConfig:
        if not self.idle < self.flight:
            problems_from([(("idle",), f"must be < flight ({self.flight}) (got {self.idle})")])
        return self


class CollectiveTrimConfig(ConfigModel):
    """``collective_trim:``: the hover collective the controller finds for itself
    (:mod:`companion.uav.trim`): outside ``zone_m`` of its altitude target and slower than
    ``still_mps`` vertically, the collective's offset from the servos' neutral moves
    ``rate_per_s`` (normalized collective per second, 1 = the servo travel from neutral) toward
    the target, up to ``limit``; ``sink_rate_per_s`` is its rate in the landing fallback.
    ``rate_per_s: 0`` turns it off (the paper's tables alone)."""

    rate_per_s: NonNegativeFloat = 0.025
    zone_m: NonNegativeFloat = 1.0
    limit: Annotated[float, Field(ge=0, le=1)] = 0.4
    still_mps: NonNegativeFloat = 0.2
    sink_rate_per_s: NonNegativeFloat = 0.05


class RuleBasesConfig(ConfigModel):
    """``rule_bases:``: fuzzy rule-base files (``kind: rule_base``), relative to this file."""

    roll_pitch: ExistingFile
    collective: ExistingFile
    yaw: ExistingFile


#: A waypoint of the flight plan: ``[x, y, alt]`` local ENU metres, ``alt`` above the origin.
FlightWaypoint = tuple[float, float, float]


class FlightPlanConfig(ConfigModel):
    """``flight_plan:``: take off, fly the waypoints (holding ``hold_s`` at each), land.

    ``cruise_speed_mps`` moves the hover target along each leg at that speed (a formation of
    trucks can keep up); without it the target jumps to the next waypoint (the paper's hover to
    hover transitions). ``cruise_accel_mps2`` is the target's acceleration along a leg: it
    starts from rest, slows for a turn and stops at the last waypoint at that rate (null: at
    cruise speed from the leg's first instant to its last; docs/equations.md, "Beyond the
    paper"). An alpha hovers at the start of the route until every ground vehicle it hears
    has been in the band for 2 s, for at most ``assembly_timeout_s`` (0: it departs at once,
    as the paper's; companion.uav.assembly). In flight it then flies the route at a pace set by
    its shallowest follower's depth in the band, predicted a second ahead: as planned while
    every one is (and stays) at least ``pace_full_depth_m`` inside, slower nearer the edge,
    waiting while one is outside, for at most ``pace_patience_s`` per excursion
    (``pace_full_depth_m: 0``: the planned speed throughout, as the paper's).
    A take-off that has not reached its altitude ``takeoff_timeout_s`` after its target did
    lands from where it is; a landing not down ``land_timeout_s`` after its target
    reached the bottom sinks at ``land_fallback_sink_mps`` until it touches down (null: no
    timeout; companion.uav.flight).
    """

    takeoff_altitude_m: Annotated[float, Field(gt=0, le=120)]
    waypoints: tuple[FlightWaypoint, ...] = ()
    acceptance_radius_m: PositiveFloat = 1.0
    hold_s: NonNegativeFloat = 5.0
    cruise_speed_mps: PositiveFloat | None = None
    cruise_accel_mps2: PositiveFloat | None = 0.3
    assembly_timeout_s: NonNegativeFloat = 120.0
    pace_full_depth_m: NonNegativeFloat = 0.5
    pace_patience_s: PositiveFloat = 20.0
    takeoff_timeout_s: PositiveFloat | None = 60.0
    land_timeout_s: PositiveFloat | None = 30.0
    land_fallback_sink_mps: Annotated[float, Field(gt=0, le=1)] = 0.3
    land: bool = True

    @model_validator(mode="after")
    def _altitudes(self) -> FlightPlanConfig:
        problems_from(
            [
                (("waypoints", index, 2), f"altitude must be in (0, 120] m (got {alt:g})")
                for index, (_, _, alt) in enumerate(self.waypoints)
                if not 0 < alt <= 120
            ]
        )
        return self


class GuidedConfig(ConfigModel):
    """``guided:`` (``control: guided``): the velocity setpoints a beta sends its autopilot.

    Horizontal: ``gain`` (m/s per unit of the total field, ~1 at the band's edge) times the field
    plus the leader's velocity (``feed_forward``) and, with ``shape_feed_forward``, the motion of
    the ring itself as the leader's ellipse turns and stretches, limited to ``max_speed_mps``;
    with ``lookahead_s`` the avoidance is taken between where the UAV and each peer will be
    that far ahead (0: where they are, as the paper; companion.nodes.uav_guided); with
    ``closing_decel_mps2`` no fresh peer UAV is closed on faster than the pair could brake from
    at that rate before dR_avoid (companion.uav.closing; null: no limit, the paper). Vertical:
    ``altitude_gain`` (m/s per m) toward the plan's take-off altitude, limited to
    ``max_climb_mps``. Peers' positions are extrapolated by their velocity over their age
    (at most ``failsafe.peer_timeout_s``). The autopilot streams its position at
    ``position_rate_hz`` (SET_MESSAGE_INTERVAL) and the messages the node does not use are off.
    """

    max_speed_mps: PositiveFloat = 8.0
    gain: PositiveFloat = 2.0
    feed_forward: bool = True
    shape_feed_forward: bool = True
    lookahead_s: Annotated[float, Field(ge=0, le=5)] = 0.0
    closing_decel_mps2: PositiveFloat | None = None
    altitude_gain: PositiveFloat = 0.5
    max_climb_mps: PositiveFloat = 1.5
    position_rate_hz: Annotated[float, Field(gt=0, le=50)] = 10.0


class UavConfig(DaemonConfig):
    """``kind: uav``: a UAV companion daemon.

    ``formation`` is the one an alpha broadcasts, or a beta's own avoidance parameters;
    ``leader`` is required for role ``beta`` and not allowed for ``alpha``. ``throttle`` and
    ``rule_bases`` are required when ``control`` is ``fuzzy``; ``control: guided`` is for role
    ``beta`` only.
    """

    kind: Literal["uav"]
    role: Literal["alpha", "beta"]
    control: Literal["fuzzy", "guided"] = "fuzzy"
    airframe: AirframeConfig = AirframeConfig()
    swash: SwashConfig = SwashConfig()
    throttle: ThrottleConfig | None = None
    rule_bases: RuleBasesConfig | None = None
    collective_trim: CollectiveTrimConfig = CollectiveTrimConfig()
    guided: GuidedConfig = GuidedConfig()
    flight_plan: FlightPlanConfig
    formation: FormationRef
    leader: LeaderConfig | None = None

    @model_validator(mode="after")
    def _role(self) -> UavConfig:
        if self.role == "beta" and self.leader is None:
            problems_from([(("leader",), "required when role is 'beta'")], near=("role",))
        if self.control == "fuzzy":
            problems_from([((name,), "required when control is 'fuzzy'")
                           for name in ("throttle", "rule_bases") if getattr(self, name) is None],
                          near=("control",))
        checks: list[tuple[tuple[str | int, ...], str]] = []
        if self.control == "guided" and self.role != "beta":
            checks.append((("control",), "'guided' is for role 'beta' only"))
        if self.role == "alpha" and self.leader is not None:
            checks.append((("leader",), "an alpha has no leader (only for role 'beta')"))
        if self.leader is not None and self.leader.sysid == self.vehicle.sysid:
            checks.append((("leader", "sysid"), "a vehicle cannot lead itself"))
        esc = self.airframe.servos.throttle
        if self.throttle is None:
            problems_from(checks)
            return self
        if self.throttle.flight > esc.max:
            checks.append(
                (("throttle", "flight"), f"must be <= airframe.servos.throttle.max ({esc.max})")
            )
        if self.throttle.idle < esc.min:
            checks.append(
                (("throttle", "idle"), f"must be >= airframe.servos.throttle.min ({esc.min})")
            )
        problems_from(checks)
        return self


register_kind("uav", UavConfig)
