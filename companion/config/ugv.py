"""``kind: ugv``: the UGV companion daemon (an Ackermann RC truck).

Role ``beta`` surrounds its ``leader`` in the ``formation``; role ``convoy`` drives the
``convoy.waypoints``, and the convoy lead broadcasts the ellipse enclosing the convoy.
``drive`` maps onto :class:`companion.ugv.drive.DriveParams` (:meth:`DriveConfig.to_params`)
and the RC outputs (ArduPilot Rover: channel 1 steering, channel 3 throttle).
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, model_validator

from companion.config.api import register_kind
from companion.config.common import DaemonConfig, LeaderConfig, PwmRange
from companion.config.formation import FormationConfig, FormationRef
from companion.config.types import (
    Channel,
    ConfigModel,
    NonNegativeFloat,
    PositiveFloat,
    SysId,
    problems_from,
)

if TYPE_CHECKING:
    from companion.ugv.drive import DriveParams
    from companion.ugv.speed import SpeedControlParams


class DriveConfig(ConfigModel):
    """``drive:``: truck geometry, limits, field-to-speed tuning and the RC outputs.

    The tuning fields are those of :class:`companion.ugv.drive.DriveParams` (angles in degrees
    here); ``speed_gain`` is the cruise gain (m/s per unit of field magnitude), ``dead_band`` /
    ``dead_band_exit`` the field magnitudes at which the truck settles / moves again.
    ``output`` is ``rc_override`` (RC_CHANNELS_OVERRIDE on the channels below) or ``guided``
    (SET_POSITION_TARGET_LOCAL_NED velocities). With ``rc_override`` the speed is closed-loop
    (:mod:`companion.ugv.speed`): ``full_throttle_speed_mps`` is the calibrated speed at full
    throttle, ``speed_p`` / ``speed_i`` the PI gains, ``esc_deadband_us`` where a non-zero throttle
    starts beyond neutral (the ESC's neutral band, or through ArduPilot Rover the RC3_DZ dead zone
    plus one percent step) and ``steering_deadband_us`` where a non-zero steering starts (RC1_DZ
    plus 1 us through Rover; 0: linear from neutral).
    ``max_lateral_accel_mps2`` limits the steering by speed (``v^2 tan(delta) / L``; null: full
    lock at any speed). A target behind the truck is looped to at full lock at
    ``behind_speed_mps`` (null: :meth:`loop_speed`, the fastest that limit allows at full
    lock); one asking for less than ``behind_min_mps`` is waited for instead (0: always loop;
    null: the loop's speed), or backed toward with ``reverse_allowed``. ``stop_clearance_m`` is
    the room beyond a neighbour's avoidance radius within which a truck stops rather than back
    toward it or drive at it unheard. docs/equations.md, "Beyond the paper".
    """

    wheelbase_m: PositiveFloat = 0.335
    max_steer_deg: Annotated[float, Field(gt=0, lt=90)] = 30.0
    max_speed_mps: PositiveFloat = 3.0
    speed_gain: PositiveFloat = 1.5
    lookahead_m: PositiveFloat = 1.2
    slow_turn: Annotated[float, Field(ge=0, le=1)] = 1.0
    turn_speed_floor: Annotated[float, Field(ge=0, le=1)] = 0.25
    dead_band: NonNegativeFloat = 0.05
    dead_band_exit: NonNegativeFloat = 0.15
    behind_angle_deg: Annotated[float, Field(gt=0, le=180)] = 90.0
    behind_speed_mps: PositiveFloat | None = 0.6
    reverse_allowed: bool = False
    max_lateral_accel_mps2: PositiveFloat | None = 4.0
    behind_min_mps: NonNegativeFloat | None = 0.0
    stop_clearance_m: NonNegativeFloat = 1.0
    output: Literal["rc_override", "guided"] = "rc_override"
    steering_channel: Channel = 1
    throttle_channel: Channel = 3
    steering_pwm: PwmRange = PwmRange()
    throttle_pwm: PwmRange = PwmRange()
    full_throttle_speed_mps: PositiveFloat = 10.0
    speed_p: NonNegativeFloat = 0.05
    speed_i: NonNegativeFloat = 0.05
    esc_deadband_us: Annotated[float, Field(ge=0, le=200)] = 25.0
    steering_deadband_us: Annotated[float, Field(ge=0, le=200)] = 0.0

    @model_validator(mode="after")
    def _consistent(self) -> DriveConfig:
        checks = []
        if self.steering_channel == self.throttle_channel:
            checks.append(
                (
                    ("throttle_channel",),
                    f"must differ from steering_channel ({self.steering_channel})",
                )
            )
        if self.dead_band_exit < self.dead_band:
            checks.append((("dead_band_exit",), f"must be >= dead_band ({self.dead_band:g})"))
        if self.behind_min_mps is not None and self.behind_min_mps > self.max_speed_mps:
            checks.append(
                (("behind_min_mps",), f"must be <= max_speed_mps ({self.max_speed_mps:g})")
            )
        if self.behind_speed_mps is not None and self.behind_speed_mps > self.max_speed_mps:
            checks.append(
                (("behind_speed_mps",), f"must be <= max_speed_mps ({self.max_speed_mps:g})")
            )
        problems_from(checks)
        return self

    def loop_speed(self) -> float:
        """The speed of the full-lock loop toward a target behind: ``behind_speed_mps``, or
        with null the fastest the lateral-acceleration limit allows at full lock,
        ``sqrt(a_max L / tan(max_steer))`` (the E-Maxx at 4 m/s^2: 1.52 m/s), at most
        ``max_speed_mps`` (and ``max_speed_mps`` itself without a limit)."""
        if self.behind_speed_mps is not None:
            return self.behind_speed_mps
        if self.max_lateral_accel_mps2 is None:
            return self.max_speed_mps
        tan = math.tan(math.radians(self.max_steer_deg))
        return min(self.max_speed_mps,
                   math.sqrt(self.max_lateral_accel_mps2 * self.wheelbase_m / tan))

    def speed_control(self) -> SpeedControlParams:
        """The :class:`companion.ugv.speed.SpeedControlParams` of this section."""
        from companion.ugv.speed import SpeedControlParams

        return SpeedControlParams(
            full_throttle_speed_mps=self.full_throttle_speed_mps,
            kp=self.speed_p,
            ki=self.speed_i,
            esc_deadband_us=self.esc_deadband_us,
        )

    def to_params(self) -> DriveParams:
        """Build the :class:`companion.ugv.drive.DriveParams` of this section."""
        from companion.ugv.drive import DriveParams

        return DriveParams(
            wheelbase_m=self.wheelbase_m,
            max_steer_rad=math.radians(self.max_steer_deg),
            max_speed_mps=self.max_speed_mps,
            speed_gain=self.speed_gain,
            lookahead_m=self.lookahead_m,
            slow_turn=self.slow_turn,
            turn_speed_floor=self.turn_speed_floor,
            dead_band=self.dead_band,
            dead_band_exit=self.dead_band_exit,
            behind_angle=math.radians(self.behind_angle_deg),
            behind_speed_mps=self.loop_speed(),
            reverse_allowed=self.reverse_allowed,
            behind_min_mps=(
                self.loop_speed() if self.behind_min_mps is None else self.behind_min_mps
            ),
            max_lateral_accel_mps2=(
                math.inf if self.max_lateral_accel_mps2 is None else self.max_lateral_accel_mps2
            ),
            stop_clearance_m=self.stop_clearance_m,
        )


class Waypoint(ConfigModel):
    """A road waypoint: ``[x, y]`` in local ENU metres, or ``{lat: .., lon: ..}`` in degrees.

    Exactly one of the two forms is set: ``x``/``y``, or ``lat``/``lon``.
    """

    x: float | None = None
    y: float | None = None
    lat: Annotated[float, Field(ge=-90, le=90)] | None = None
    lon: Annotated[float, Field(ge=-180, le=180)] | None = None

    @model_validator(mode="before")
    @classmethod
    def _from_pair(cls, value: Any) -> Any:
        if isinstance(value, tuple | list):
            numbers = all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            if len(value) != 2 or not numbers:
                raise ValueError(
                    f"must be [x, y] in metres (ENU) or {{lat: .., lon: ..}} (got {list(value)})"
                )
            return {"x": value[0], "y": value[1]}
        return value

    @model_validator(mode="after")
    def _one_form(self) -> Waypoint:
        enu = self.x is not None or self.y is not None
        geo = self.lat is not None or self.lon is not None
        if enu and geo:
            raise ValueError("give [x, y] (ENU metres) or {lat: .., lon: ..}, not both")
        if not enu and not geo:
            raise ValueError("must be [x, y] in metres (ENU) or {lat: .., lon: ..}")
        names = ("x", "y") if enu else ("lat", "lon")
        problems_from(
            [
                ((name,), "required field is missing")
                for name in names
                if getattr(self, name) is None
            ]
        )
        return self

    @property
    def is_geodetic(self) -> bool:
        """True for a ``{lat, lon}`` waypoint, false for ``[x, y]`` ENU."""
        return self.lat is not None


class ConvoyConfig(ConfigModel):
    """``convoy:`` (role ``convoy``): the road, the speed, and the enclosing ellipse.

    The convoy ``lead`` broadcasts the ellipse that encloses itself and the other convoy trucks,
    ``members`` (their system ids), with ``clearance_m`` to spare and semi-axes of at least
    ``min_semi_axis_m``. Its heading is the trucks' mean velocity (``heading: velocity``, the
    paper's direction of travel) or the convoy's axis from its tail (the last of ``members``,
    listed in driving order) to the lead (``axis``), low-passed over ``heading_tau_s`` (0: not)
    and turning at most ``heading_rate_max_deg_s`` (null: unlimited); its semi-axes shrink at
    most ``shrink_rate_max_mps`` (null: unlimited); companion.ugv.core.
    """

    waypoints: Annotated[tuple[Waypoint, ...], Field(min_length=2)]
    speed_mps: PositiveFloat
    lead: bool = False
    members: tuple[SysId, ...] = ()
    clearance_m: PositiveFloat = 2.0
    min_semi_axis_m: PositiveFloat = 3.0
    heading: Literal["velocity", "axis"] = "velocity"
    heading_tau_s: NonNegativeFloat = 0.0
    heading_rate_max_deg_s: PositiveFloat | None = None
    shrink_rate_max_mps: PositiveFloat | None = None

    @model_validator(mode="after")
    def _members(self) -> ConvoyConfig:
        checks: list[tuple[tuple[str | int, ...], str]] = []
        seen: set[int] = set()
        for index, sysid in enumerate(self.members):
            if sysid in seen:
                checks.append((("members", index), f"system id {sysid} is listed twice"))
            seen.add(sysid)
        problems_from(checks)
        return self


class UgvConfig(DaemonConfig):
    """``kind: ugv``: a UGV companion daemon.

    ``leader`` and ``formation`` are required for role ``beta`` (the formation is used until the
    leader broadcasts one, and always for avoidance); ``convoy`` is required for role ``convoy``.
    """

    kind: Literal["ugv"]
    role: Literal["beta", "convoy"]
    leader: LeaderConfig | None = None
    formation: FormationRef | None = None
    drive: DriveConfig = DriveConfig()
    convoy: ConvoyConfig | None = None

    @model_validator(mode="after")
    def _role(self) -> UgvConfig:
        need = {"beta": ("leader", "formation"), "convoy": ("convoy",)}[self.role]
        missing = [
            ((name,), f"required when role is {self.role!r}")
            for name in need
            if getattr(self, name) is None
        ]
        problems_from(missing, near=("role",))
        checks: list[tuple[tuple[str | int, ...], str]] = []
        if self.leader is not None and self.leader.sysid == self.vehicle.sysid:
            checks.append((("leader", "sysid"), "a vehicle cannot lead itself"))
        if self.role == "beta" and self.convoy is not None:
            checks.append((("convoy",), "only for role 'convoy'"))
        if self.convoy is not None and self.vehicle.sysid in self.convoy.members:
            checks.append(
                (
                    ("convoy", "members"),
                    f"lists the other convoy trucks, not this one ({self.vehicle.sysid})",
                )
            )
        problems_from(checks)
        return self


__all__ = ["ConvoyConfig", "DriveConfig", "FormationConfig", "PwmRange", "UgvConfig", "Waypoint"]

register_kind("ugv", UgvConfig)
