"""UavCore: one control step of the UAV companion, pure (paper section 3).

``step(now, state)`` runs the flight state machine, the hover controller (four Sugeno FIS), the
CCPM mixing and eq 17, and returns the servo pulses by channel (RC_CHANNELS_OVERRIDE, 1-based;
docs/architecture.md: 1, 2, 3 swash in azimuth order, 4 tail, 8 throttle) with the phase, the hover
target and the command actually sent. The hover controller's position integrators (see
:mod:`companion.uav.hover`) advance only while airborne and are cleared in every ground phase;
the collective trim (:mod:`companion.uav.trim`) also on the pad in TAKEOFF and LAND, and sinks
at the state machine's ``sink_mps`` in LAND's fallback.
No I/O, no clock: ``now`` is passed in; the commands
``arm``, ``start``, ``land``, ``abort`` and ``disarm`` are method calls.

Guards applied to every output, whatever the controllers say:

- throttle is idle while disarmed (and armed but not started);
- collective at minimum, cyclic and tail neutral in every ground phase (DISARMED, ARMED, SPOOL_UP,
  SPOOL_DOWN); during TAKEOFF the collective is capped by a rising limit from minimum;
- LAND after skid contact (:mod:`companion.uav.touchdown`): the held hover cyclic scaled down
  with the falling collective cap, the tail neutral, the collective table under that cap;
- BLIND_LAND (the position estimate lost in the air, docs/failsafes.md): no position or
  velocity is used; :meth:`companion.uav.hover.HoverController.blind_command` levels the heli on
  attitude and IMU acceleration, holds the tail neutral and sets the collective the state
  machine's ``blind_collective`` below the trim; the integrators are held (they advance only
  while airborne on a valid state);
- the swash servos stay in [-1, 1] by :func:`companion.uav.ccpm.limit_mix` (``mix_limited`` in
  plain floats), and every pulse (eq 17, :func:`companion.uav.pulses.pulse_width`) is rounded and
  clipped into its servo's whole-microsecond [ceil(min), floor(max)].

"Collective minimum" is the normalized collective -1: with cyclic neutral, every swash servo at
its eq 17 end for -1 (``min``, or ``max`` for a reversed servo).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

from companion.state import VehicleState
from companion.uav import ccpm
from companion.uav.flight import (
    GROUND_PHASES,
    FlightCommand,
    FlightParams,
    FlightPhase,
    FlightStateMachine,
    Waypoint,
)
from companion.uav.hover import HoverCommand, HoverController, HoverTarget
from companion.uav.pulses import Servo, pulse_width
from companion.uav.throttle import ThrottleRamp

__all__ = ["AirframeParams", "Channels", "UavCore", "UavOutput"]

#: phases whose collective trim tracks on the ground too: on the pad in TAKEOFF (a heavy heli
#: the table cannot lift) and after touchdown in LAND (:mod:`companion.uav.trim`)
_TRIM_ON_GROUND = frozenset({FlightPhase.TAKEOFF, FlightPhase.LAND})


@dataclass(frozen=True)
class Channels:
    """RC channels, 1-based (docs/architecture.md defaults)."""

    swash: tuple[int, ...] = (1, 2, 3)
    tail: int = 4
    throttle: int = 8

    def __post_init__(self) -> None:
        object.__setattr__(self, "swash", tuple(int(c) for c in self.swash))
        allc = (*self.swash, self.tail, self.throttle)
        if len(set(allc)) != len(allc) or min(allc) < 1:
            raise ValueError(f"channels must be distinct and >= 1, got {allc}")


@dataclass(frozen=True)
class AirframeParams:
    """Servo trims and limits, throttle ramp, swash geometry and channel map of one heli.

    ``swash_servos`` are in azimuth order (``azimuths_deg``, clockwise from the nose seen from
    above) and go to ``channels.swash`` in that order. Neutrals are the trimmed hover pulses
    (eq 17's N); ``throttle_servo`` gives the throttle channel's limits.
    """

    swash_servos: tuple[Servo, ...]
    tail_servo: Servo
    throttle_servo: Servo
    throttle: ThrottleRamp
    azimuths_deg: tuple[float, ...] = ccpm.DEFAULT_AZIMUTHS_DEG
    channels: Channels = field(default_factory=Channels)

    def __post_init__(self) -> None:
        object.__setattr__(self, "swash_servos", tuple(self.swash_servos))
        object.__setattr__(self, "azimuths_deg", tuple(float(a) for a in self.azimuths_deg))
        n = len(self.swash_servos)
        if n != len(self.azimuths_deg) or n != len(self.channels.swash):
            raise ValueError(f"{n} swash servos need as many azimuths and swash channels, got "
                             f"{len(self.azimuths_deg)} and {len(self.channels.swash)}")
        ccpm.mixing_matrix(self.azimuths_deg)
        t, s = self.throttle, self.throttle_servo
        if not (s.min <= t.idle_us and t.flight_us <= s.max):
            raise ValueError(f"throttle idle {t.idle_us} .. flight {t.flight_us} must lie in the "
                             f"throttle servo's [{s.min}, {s.max}]")

    @classmethod
    def from_mapping(cls, doc: Mapping[str, Any]) -> AirframeParams:
        """From plain values, e.g. a parsed config section::

            {"swash_servos": [{"min": 1000, "neutral": 1533, "max": 2000, "reversed": False}, ...],
             "tail_servo": {...}, "throttle_servo": {...},
             "throttle": {"idle_us": 1000, "flight_us": 1750, "spool_up_s": 10, "spool_down_s": 5},
             "azimuths_deg": [0, 120, 240], "channels": {"swash": [1, 2, 3], "tail": 4,
             "throttle": 8}}
        """
        extra = {}
        if "azimuths_deg" in doc:
            extra["azimuths_deg"] = tuple(doc["azimuths_deg"])
        if "channels" in doc:
            extra["channels"] = Channels(**doc["channels"])
        return cls(swash_servos=tuple(Servo(**s) for s in doc["swash_servos"]),
                   tail_servo=Servo(**doc["tail_servo"]),
                   throttle_servo=Servo(**doc["throttle_servo"]),
                   throttle=ThrottleRamp(**doc["throttle"]), **extra)


class UavOutput(NamedTuple):
    """One step's result: pulses by channel (us), and what produced them (a named tuple, like
    :class:`companion.uav.hover.HoverTarget`)."""

    pulses: dict[int, int]
    phase: FlightPhase
    target: HoverTarget | None
    command: HoverCommand
    servos: tuple[float, ...]
    throttle_us: float
    waypoint_index: int | None


def _limits(servo: Servo) -> tuple[int, int]:
    """The whole-microsecond range of a servo: ``[ceil(min), floor(max)]``."""
    return math.ceil(servo.min), math.floor(servo.max)


def _pulse(value: float, limits: tuple[int, int]) -> int:
    """``value`` (us) rounded and clipped into ``limits`` (:func:`_limits`)."""
    lo, hi = limits
    us = round(value)
    return lo if us < lo else hi if us > hi else us


#: the command of every ground phase: collective minimum, cyclic and tail neutral
_GROUND_COMMAND = HoverCommand(0.0, 0.0, -1.0, 0.0)


class UavCore:
    """The UAV companion's control core."""

    def __init__(self, airframe: AirframeParams, flight: FlightParams,
                 controller: HoverController) -> None:
        self.airframe = airframe
        self.controller = controller
        self.fsm = FlightStateMachine(flight, airframe.throttle)
        # Looked up once for the loop: the mixing rows, and (channel, servo, pulse limits) of the
        # eq 17 outputs (the swash servos in azimuth order, then the tail) and of the throttle.
        self._rows = ccpm.cyclic_rows(airframe.azimuths_deg)
        ch = airframe.channels
        self._eq17 = tuple((c, sv, _limits(sv)) for c, sv in zip(
            (*ch.swash, ch.tail), (*airframe.swash_servos, airframe.tail_servo), strict=True))
        self._throttle = (ch.throttle, _limits(airframe.throttle_servo))

    @property
    def phase(self) -> FlightPhase:
        return self.fsm.phase

    def arm(self, now: float) -> bool:
        return self.fsm.arm(now)

    def disarm(self, now: float) -> bool:
        return self.fsm.disarm(now)

    def start(self, now: float, waypoints: Sequence[Waypoint] = ()) -> bool:
        return self.fsm.start(now, waypoints)

    def take_over(self, now: float, state: VehicleState, height_above_home: float) -> bool:
        """Land a heli found flying (:meth:`FlightStateMachine.take_over`)."""
        return self.fsm.take_over(now, state, height_above_home)

    def land(self, now: float) -> bool:
        return self.fsm.land(now)

    def abort(self, now: float) -> bool:
        return self.fsm.abort(now)

    def hold_departure(self, now: float, hold: bool) -> None:
        """Keep the first leg at its start while ``hold`` (:meth:`FlightStateMachine.
        hold_departure`)."""
        self.fsm.hold_departure(now, hold)

    def set_pace(self, now: float, pace: float) -> None:
        """Fly the legs at ``pace`` (0..1) of their speed profile from ``now``
        (:meth:`FlightStateMachine.set_pace`)."""
        self.fsm.set_pace(now, pace)

    @property
    def departed(self) -> bool:
        return self.fsm.departed

    def set_target(self, target: HoverTarget | None) -> None:
        """Hover at ``target`` in MISSION instead of the flight plan (the UAV beta's setpoint
        from its field vector); ``None`` returns to the plan."""
        self.fsm.set_target(target)

    @property
    def home(self) -> tuple[float, float, float, float] | None:
        """(x, y, z, heading) recorded at spool-up."""
        return self.fsm.home

    def airborne(self) -> bool:
        return self.fsm.airborne()

    def _on_skids(self, now: float, state: VehicleState, fc: FlightCommand) -> HoverCommand:
        """LAND after skid contact (:mod:`companion.uav.touchdown`): the held hover cyclic
        scaled by ``fc.cyclic_scale``, the tail neutral, and the collective table (the trim
        held) under the falling cap."""
        trim = self.controller.trim
        roll, pitch = (0.0, 0.0) if trim is None else (trim[0], trim[1])
        k = fc.cyclic_scale
        col = self.controller.command(state, fc.target, now, trim=False).collective
        return HoverCommand(k * roll, k * pitch, min(col, fc.collective_cap), 0.0)

    def step(self, now: float, state: VehicleState) -> UavOutput:
        """One control step at ``now`` (module docstring): the state machine's command, the
        hover controller (or the ground / blind command), CCPM and eq 17 pulses by channel."""
        fc = self.fsm.step(now, state)
        phase = fc.phase
        if fc.target is None or phase in GROUND_PHASES:
            cmd = _GROUND_COMMAND
            self.controller.reset()
        elif fc.cyclic_scale is not None:
            cmd = self._on_skids(now, state, fc)
        elif fc.blind_collective is not None:
            cmd = self.controller.blind_command(state, fc.blind_collective)
        else:
            airborne = self.fsm.airborne()
            trim = state.valid and (airborne or phase in _TRIM_ON_GROUND)
            cmd = self.controller.command(state, fc.target, now,
                                          integrate=airborne and state.valid, trim=trim,
                                          sink_mps=fc.sink_mps, ceiling=fc.collective_cap)
            if cmd.collective > fc.collective_cap:
                cmd = HoverCommand(cmd.roll, cmd.pitch, fc.collective_cap, cmd.yaw)
        self.fsm.note_collective(cmd.collective)
        throttle = fc.throttle_us
        if phase is FlightPhase.DISARMED or phase is FlightPhase.ARMED:
            throttle = self.airframe.throttle.idle_us
        servos = ccpm.limit_mix(cmd.roll, cmd.pitch, cmd.collective, self._rows)
        pulses = {}
        for (ch, servo, (lo, hi)), a in zip(self._eq17, (*servos, cmd.yaw), strict=True):
            us = round(pulse_width(a, servo))
            pulses[ch] = lo if us < lo else hi if us > hi else us
        ch, limits = self._throttle
        pulses[ch] = _pulse(throttle, limits)
        # positional, in field order (pulses, phase, target, command, servos, throttle_us,
        # waypoint_index): keyword construction of a NamedTuple costs more
        return UavOutput(pulses, phase, fc.target, cmd, servos, throttle, fc.waypoint_index)
