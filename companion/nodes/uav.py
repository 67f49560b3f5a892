"""The UAV node: a helicopter's :class:`~companion.uav.core.UavCore` on its vehicle link and the
field bus (paper section 3: the fuzzy hover controllers, eq 17 pulse widths, CCPM mixing and the
throttle ramps all run in the core; this module is the I/O around it).

Each :meth:`UavNode.step` (docs/architecture.md, "One core, two clocks"):

1. polls the vehicle link (own telemetry) and the field bus (peers, formations, heartbeats);
2. asks the autopilot for its telemetry at the loop rate (MAV_CMD_SET_MESSAGE_INTERVAL for
   ATTITUDE, GLOBAL_POSITION_INT and SCALED_IMU), for GPS_RAW_INT and SYS_STATUS
   (:data:`~companion.nodes.common.HEALTH_STREAMS`), and switches off what no node reads
   (:data:`~companion.nodes.common.UNREAD_STREAMS`), repeated every few seconds: idempotent;
3. the go signal: the node starting *is* the order to fly, in SITL and in the field (the daemon is
   started by systemd or by the world when the flight is wanted; there is no separate "start"
   input). Once its telemetry is valid the node arms the core and, once its first RC override has
   gone out (ArduCopter refuses to arm without RC input), sends COMMAND_LONG arm (at most once a
   second) with the throttle override at idle; when the autopilot reports armed the core
   starts the flight plan (spool-up, take-off, waypoints, land, spool-down). It flies once: after
   the spool-down it disarms the autopilot and stays on the ground. A node that starts while its
   heli is armed and already higher above home than ``landed_height_m`` (GLOBAL_POSITION_INT's
   relative altitude: the daemon restarted in the air) takes over at flight throttle and lands
   where it is (:meth:`~companion.uav.core.UavCore.take_over`);
4. role ``beta``: moves the core's hover setpoint with its field vector (below);
5. steps the core with the own state (acceleration converted to the kinematic ENU acceleration
   the controllers take, :func:`companion.uav.hover.kinematic_acceleration`) and sends the servo
   pulses as RC_CHANNELS_OVERRIDE every step (>= 50 Hz with the default loop rate); the
   autopilot's RC_OVERRIDE_TIME is the receiving side's guard;
6. broadcasts HEARTBEAT, GLOBAL_POSITION_INT and, for role ``alpha``, the FORMATION: centre = own
   x, y; heading = ground track when moving faster than ``TRACK_MIN_SPEED_MPS``
   (``companion.nodes.common``), else its yaw; parameters from ``cfg.formation``; velocity =
   own horizontal velocity (feed-forward for the followers).

Role ``beta`` (docs/architecture.md, "UAV beta: its field vector moves its hover setpoint"): in
MISSION the setpoint is ``own position + lookahead_s * (field_gain * v + leader velocity)`` with
``v`` the total field (eq 12 plus eqs 13-16 avoidance of every fresh peer UAV; UGVs are below it)
around the leader's broadcast formation, or around the leader's position with ``cfg.formation``
when it broadcasts none; the altitude stays at the plan's take-off altitude and the heading at
its own. Leader stale past ``leader.timeout_s``: hover in place (the last setpoint is held).

Safe exit (SIGTERM): :meth:`UavNode.land_step` aborts (land if airborne, else spool down) and
keeps flying the core; :meth:`UavNode.landed` is true once the core is back to DISARMED;
:meth:`UavNode.release` gives the RC channels back only when on the ground and disarmed.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np

from companion.angles import wrap_pi
from companion.config.rule_base import load_integral, load_rule_base
from companion.formation import FormationParams, field_vector
from companion.formation.heading import turn_toward
from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import RateTimer
from companion.link.transport import MavEndpoint
from companion.link.vehicle import (
    arm_disarm,
    rc_override_values,
    rc_release_all,
)
from companion.nodes.common import (
    AUTOPILOT_COMPONENT,
    HEALTH_STREAMS,
    UNREAD_STREAMS,
    NodeLinks,
    track_or_heading,
)
from companion.state import PeerState, VehicleState
from companion.uav.assembly import AssemblyGate, FormationPace
from companion.uav.core import AirframeParams, Channels, UavCore, UavOutput
from companion.uav.flight import FlightParams, FlightPhase, Waypoint
from companion.uav.hover import (
    HoverController,
    HoverTarget,
    IntegralGains,
    kinematic_acceleration,
)
from companion.uav.pulses import Servo
from companion.uav.throttle import ThrottleRamp
from companion.uav.trim import TrimGains

__all__ = ["BETA_FIELD_GAIN", "BETA_LOOKAHEAD_S", "UavNode",
           "airframe_from_config", "core_from_config", "flight_from_config"]

#: ground speed (m/s) above which the alpha's broadcast heading is its ground track
#: fastest rotation of the broadcast formation (rad/s): a 90 degree turn of the alpha turns the
#: ring in 18 s (about the pace of a corner rounded over 25 m at 1.5 m/s), so trucks on it can
#: follow instead of finding themselves outside a snapped band
FORMATION_TURN_RATE = math.radians(5.0)
#: beta: seconds of travel along the field vector (plus the leader's velocity) to the setpoint
BETA_LOOKAHEAD_S = 2.0
#: beta: field vector (dimensionless, ~1 at the band's edge) to metres per second
BETA_FIELD_GAIN = 1.0
#: telemetry the hover loop needs at the loop rate
STREAMS = (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
           mavlink.MAVLINK_MSG_ID_SCALED_IMU)


def _servo(s: Any) -> Servo:
    return Servo(min=float(s.min), neutral=float(s.neutral), max=float(s.max),
                 reversed=bool(s.reversed))


def airframe_from_config(cfg: Any) -> AirframeParams:
    """``airframe``, ``swash`` and ``throttle`` of a :class:`companion.config.UavConfig`."""
    sv = cfg.airframe.servos
    th = cfg.throttle
    return AirframeParams(
        swash_servos=(_servo(sv.swash1), _servo(sv.swash2), _servo(sv.swash3)),
        tail_servo=_servo(sv.tail),
        throttle_servo=_servo(sv.throttle),
        throttle=ThrottleRamp(idle_us=float(th.idle), flight_us=float(th.flight),
                              spool_up_s=float(th.ramp_up_s), spool_down_s=float(th.ramp_down_s)),
        azimuths_deg=tuple(cfg.swash.azimuths_deg),
        channels=Channels(swash=(sv.swash1.channel, sv.swash2.channel, sv.swash3.channel),
                          tail=sv.tail.channel, throttle=sv.throttle.channel),
    )


def flight_from_config(cfg: Any) -> FlightParams:
    """``flight_plan`` and ``failsafe.estimator_timeout_s`` of a UAV config (the other flight
    parameters keep their defaults)."""
    plan = cfg.flight_plan
    return FlightParams(takeoff_altitude_m=float(plan.takeoff_altitude_m),
                        acceptance_radius_m=float(plan.acceptance_radius_m),
                        hold_s=float(plan.hold_s), land_after_mission=bool(plan.land),
                        cruise_speed_mps=plan.cruise_speed_mps,
                        cruise_accel_mps2=plan.cruise_accel_mps2,
                        estimator_timeout_s=float(cfg.failsafe.estimator_timeout_s),
                        takeoff_timeout_s=plan.takeoff_timeout_s,
                        land_timeout_s=plan.land_timeout_s,
                        land_fallback_sink_mps=float(plan.land_fallback_sink_mps))


def _pace_from(plan: Any) -> FormationPace | None:
    """The formation pace of a flight plan (None: off, or no cruise speed to pace). It changes
    at most ``2 cruise_accel / cruise_speed`` per second: the pace changes the carrot's speed
    at most twice as fast as its profile does (a follower leaves the band in about a second
    once it starts to; 1 m/s^2 at most without a profile acceleration)."""
    if not plan.pace_full_depth_m or plan.cruise_speed_mps is None:
        return None
    accel = plan.cruise_accel_mps2
    rate = (1.0 if accel is None else 2.0 * accel) / plan.cruise_speed_mps
    return FormationPace(plan.pace_full_depth_m, rate, plan.pace_patience_s)


def controller_from_config(cfg: Any) -> HoverController:
    """The four fuzzy controllers from the ``rule_bases`` files (``kind: rule_base``), with
    the position integrators of the roll/pitch and collective sections."""
    rb = cfg.rule_bases
    return HoverController(
        load_rule_base(rb.roll_pitch, "roll_pitch"), load_rule_base(rb.collective, "collective"),
        load_rule_base(rb.yaw, "yaw"),
        IntegralGains.from_mapping(load_integral(rb.roll_pitch, "roll_pitch")),
        IntegralGains.from_mapping(load_integral(rb.collective, "collective")),
        TrimGains(**cfg.collective_trim.model_dump()))


def core_from_config(cfg: Any) -> UavCore:
    return UavCore(airframe_from_config(cfg), flight_from_config(cfg), controller_from_config(cfg))


class UavNode:
    """One UAV companion: links + core. ``step(now)`` is the whole control cycle.

    ``lookahead_s`` and ``field_gain`` shape a beta's setpoint (module docstring).
    """

    def __init__(
        self,
        cfg: Any,
        vehicle: MavEndpoint,
        bus: MavEndpoint,
        wall_clock: Callable[[], float],
        lookahead_s: float = BETA_LOOKAHEAD_S,
        field_gain: float = BETA_FIELD_GAIN,
    ) -> None:
        self.cfg = cfg
        self.links = NodeLinks(cfg, vehicle, bus, wall_clock, mavlink.MAV_TYPE_HELICOPTER)
        self.core = core_from_config(cfg)
        self.role = cfg.role
        self.formation = cfg.formation.to_params()
        self.tangential = cfg.formation.tangential
        self.leader = cfg.leader.sysid if cfg.leader is not None else None
        self.leader_timeout = cfg.leader.timeout_s if cfg.leader is not None else math.inf
        self.peer_timeout = float(cfg.failsafe.peer_timeout_s)
        self.lookahead_s = float(lookahead_s)
        self.field_gain = float(field_gain)
        loop_us = 1e6 / float(cfg.loop_rate_hz)
        self.streams = {**UNREAD_STREAMS, **HEALTH_STREAMS, **dict.fromkeys(STREAMS, loop_us)}
        self.arm_timer = RateTimer(1.0)
        #: whether the node's RC overrides have gone out once: ArduCopter refuses to arm before
        #: it has RC input ("PreArm: RC not found", AP_Arming_Copter::rc_throttle_failsafe_checks)
        self.pulses_sent = False
        self.last_output: UavOutput | None = None
        self.own = VehicleState()
        self._phi: float | None = None
        self._phi_at: float | None = None
        self._phi_rate = 0.0
        self.started = False
        self.stopping = False
        self.beta_target: HoverTarget | None = None
        self.field: np.ndarray = np.zeros(2)
        self.released = False
        self.airborne_restarts = 0
        wait = cfg.flight_plan.assembly_timeout_s
        self._assembly = AssemblyGate(float(wait)) if wait else None
        self._pace = _pace_from(cfg.flight_plan) if self.role == "alpha" else None

    @property
    def sysid(self) -> int:
        return self.links.sysid

    @property
    def phase(self) -> FlightPhase:
        return self.core.phase

    # ------------------------------------------------------------------ the cycle
    def step(self, now: float) -> UavOutput:
        self._poll(now)
        own = self.own
        self.links.keep_streams(now, self.streams)
        self._sequence(now, own)
        if self.role == "beta" and self.core.phase is FlightPhase.MISSION:
            self._beta_setpoint(now, own)
        if self.role == "alpha" and self.core.phase is FlightPhase.MISSION:
            self._wait_for_formation(now)
        out = self.core.step(now, own)
        self.last_output = out
        if not self.released:
            self.links.vehicle.send_values(
                mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE,
                *rc_override_values(self.sysid, AUTOPILOT_COMPONENT, out.pulses))
            self.pulses_sent = True
        self._broadcast(now, own)
        return out

    def _poll(self, now: float) -> None:
        links = self.links
        links.poll(now)
        own = links.telemetry.state(now)
        own.acceleration = kinematic_acceleration(own.acceleration, own.roll, own.pitch,
                                                  own.heading)
        self.own = own

    def _sequence(self, now: float, own: VehicleState) -> None:
        """Arm, start once, disarm after the flight; abort when the autopilot disarms in flight."""
        core = self.core
        phase = core.phase
        if not self.started and not self.stopping:
            above = self.links.telemetry.height_above_home
            if phase is FlightPhase.DISARMED and own.armed and above is not None \
                    and core.take_over(now, own, above):
                # Armed before this node armed anything, and in the air: a daemon restarted in
                # flight. Land it.
                self.started = True
                self.airborne_restarts += 1
                return
            if phase is FlightPhase.DISARMED and own.valid:
                core.arm(now)
                phase = core.phase
            if phase is FlightPhase.ARMED:
                if own.armed and own.valid:
                    core.start(now, self._waypoints(own))
                    self.started = True
                elif self.pulses_sent and self.arm_timer.due(now):
                    self.links.vehicle.send(arm_disarm(self.sysid, AUTOPILOT_COMPONENT, True))
            return
        if phase not in (FlightPhase.DISARMED, FlightPhase.ARMED) and not own.armed \
                and self.links.telemetry.heartbeat_at is not None:
            core.abort(now)
        if phase in (FlightPhase.DISARMED, FlightPhase.ARMED) and own.armed \
                and self.arm_timer.due(now):
            if phase is FlightPhase.ARMED:
                core.disarm(now)
            self.links.vehicle.send(arm_disarm(self.sysid, AUTOPILOT_COMPONENT, False))

    def _waypoints(self, own: VehicleState) -> tuple[Waypoint, ...]:
        """The plan's waypoints (altitude above the field origin) as heights above home."""
        if self.role != "alpha":
            return ()
        home_z = float(own.position[2])
        return tuple(Waypoint(float(x), float(y), float(alt) - home_z)
                     for x, y, alt in self.cfg.flight_plan.waypoints)

    # ------------------------------------------------------------------ role beta
    def _leader_formation(self, now: float) -> tuple[np.ndarray, float, FormationParams, str,
                                                     np.ndarray] | None:
        bus = self.links.bus
        if self.leader is None:
            return None
        f = bus.formation(self.leader, now, self.leader_timeout)
        peer = bus.peers.get(self.leader)
        peer_fresh = peer is not None and peer.age(now) <= self.leader_timeout
        if f is not None:
            params = FormationParams.of(f)
            if f.velocity is not None:
                vel = np.asarray(f.velocity, dtype=float)[:2]
            elif peer_fresh:
                vel = np.asarray(peer.velocity, dtype=float)[:2]
            else:
                vel = np.zeros(2)
            return np.asarray(f.center, float)[:2], float(f.heading), params, f.tangential, vel
        if peer_fresh:
            vel = np.asarray(peer.velocity, dtype=float)[:2]
            heading = track_or_heading(vel, None, peer.heading)
            return np.asarray(peer.position, float)[:2], heading, self.formation, \
                self.tangential, vel
        return None

    def _avoided(self, now: float) -> list[PeerState]:
        return [p for p in self.links.bus.peers.fresh(now, self.peer_timeout)
                if p.sysid in self.links.uav_peers and p.sysid != self.leader]

    def _beta_setpoint(self, now: float, own: VehicleState) -> None:
        home = self.core.home
        if home is None:
            return
        leader = self._leader_formation(now) if own.valid else None
        if leader is None:
            if self.beta_target is None:
                self.beta_target = HoverTarget(float(own.position[0]), float(own.position[1]),
                                               home[2] + self.cfg.flight_plan.takeoff_altitude_m,
                                               float(own.heading))
                self.core.set_target(self.beta_target)
            return
        center, heading, params, tangential, vel = leader
        others = self._avoided(now)
        neighbors = np.array([p.position[:2] for p in others]) if others else None
        xy = np.asarray(own.position, dtype=float)[:2]
        self.field = field_vector(xy, center, heading, params, neighbors, tangential=tangential)
        goal = xy + self.lookahead_s * (self.field_gain * self.field + vel)
        keep = self.beta_target.heading if self.beta_target is not None else float(own.heading)
        self.beta_target = HoverTarget(float(goal[0]), float(goal[1]),
                                       home[2] + self.cfg.flight_plan.takeoff_altitude_m, keep)
        self.core.set_target(self.beta_target)

    # ------------------------------------------------------------------ broadcasts
    def _broadcast(self, now: float, own: VehicleState) -> None:
        links = self.links
        links.send_heartbeats(now)
        if not own.valid:
            return
        if links.position_timer.due(now):
            links.bus.broadcast_position(own, now)
        if self.role == "alpha" and links.formation_timer.due(now):
            vel = np.asarray(own.velocity, dtype=float)[:2]
            links.bus.broadcast_formation(
                now, np.asarray(own.position, dtype=float)[:2],
                self._formation_heading(now, track_or_heading(vel, self._phi, own.heading)),
                self.formation, self.tangential, vel)

    def _wait_for_formation(self, now: float) -> None:
        """The departure gate before the route, the formation pace along it
        (:mod:`companion.uav.assembly`)."""
        core = self.core
        if self._assembly is None and self._pace is None:
            return
        followers = self._follower_depths(now)
        if not core.departed and self._assembly is not None:
            core.hold_departure(now, self._assembly.hold(now, [inside for inside, _, _ in
                                                               followers.values()]))
        if self._pace is not None:
            edges = {sid: (inner, depth) for sid, (_, inner, depth) in followers.items()}
            core.set_pace(now, self._pace.update(now, edges))

    def _follower_depths(self, now: float) -> dict[int, tuple[bool, bool, float]]:
        """For each ground vehicle heard on the bus (fresh, not a UAV): whether its broadcast
        position is in the band (eq 6) of the formation this alpha broadcasts, whether the edge
        the formation's motion carries it toward is the inner one, and how far inside that edge
        it is (units of eq 5's ``r``; negative outside it). The formation moves with the
        alpha's horizontal velocity and turns with its broadcast heading: a follower it leaves
        behind nears the outer edge, one it comes up on, or that the turning ring sweeps
        inward, the inner one. Below 0.2 m/s the motion is taken along the formation's
        heading."""
        links, f = self.links, self.formation
        # plain floats: the same arithmetic as on numpy scalars, a third of the time at 50 Hz
        own = np.asarray(self.own.position, dtype=float)[:2].tolist()
        phi = self._phi if self._phi is not None else float(self.own.heading)
        vx, vy = np.asarray(self.own.velocity, dtype=float)[:2].tolist()
        omega = self._phi_rate
        if math.hypot(vx, vy) < 0.2:
            vx, vy, omega = math.cos(phi), math.sin(phi), 0.0
        c, s = math.cos(phi), math.sin(phi)
        vxr, vyr = c * vx + s * vy, -s * vx + c * vy
        inner, outer = f.r_star - f.dr_in, f.r_star + f.dr_out
        g2 = f.gamma * f.gamma
        out = {}
        for q in links.bus.peers.fresh(now, self.peer_timeout):
            if q.sysid == self.sysid or q.sysid in links.uav_peers:
                continue
            dx, dy = float(q.position[0]) - own[0], float(q.position[1]) - own[1]
            xr, yr = c * dx + s * dy, -s * dx + c * dy     # eq 3
            r = math.hypot(xr, f.gamma * yr)               # eq 5
            # a standing follower's motion in the formation frame: -(v) - omega x (xr, yr);
            # r shrinks (toward the inner edge) when (xr, gamma^2 yr) points against it
            toward_inner = xr * (-vxr + omega * yr) + g2 * yr * (-vyr - omega * xr) < 0.0
            out[q.sysid] = (inner <= r <= outer, toward_inner,
                            r - inner if toward_inner else outer - r)
        return out

    def _formation_heading(self, now: float, wanted: float) -> float:
        """phi of the broadcast formation: ``wanted`` (track or yaw), turned toward at no more
        than :data:`FORMATION_TURN_RATE` times the formation pace (companion.uav.assembly):
        while the alpha waits for a follower the ring does not swing its far side round. Keeps
        the rate it turned at (rad/s) for :meth:`_follower_depths`."""
        pace = self._pace.pace if self._pace is not None else 1.0
        if self._phi is None or self._phi_at is None:
            self._phi = wanted
        else:
            dt = max(0.0, now - self._phi_at)
            turned = turn_toward(self._phi, wanted, FORMATION_TURN_RATE * pace * dt)
            if dt > 0:
                self._phi_rate = wrap_pi(turned - self._phi) / dt
            self._phi = turned
        self._phi_at = now
        return self._phi

    # ------------------------------------------------------------------ safe exit
    def land_step(self, now: float) -> UavOutput:
        """One step of the exit sequence: abort once (land if airborne, else spool down), then
        keep the core flying it (pulses every step) and disarm the autopilot on the ground."""
        if not self.stopping:
            self.stopping = True
            self.started = True
            self.core.abort(now)
        return self.step(now)

    def landed(self) -> bool:
        """On the ground with the rotor spooled down (the core back to DISARMED)."""
        return self.core.phase is FlightPhase.DISARMED

    def release(self) -> bool:
        """Give every RC channel back to the radio, once, and only on the ground and disarmed
        (both by the core and by the autopilot's last heartbeat). Returns whether it was sent.
        From then on :meth:`step` sends no more overrides (the channels are the radio's)."""
        if self.released or not self.landed() or self.own.armed:
            return False
        self.links.vehicle.send(rc_release_all(self.sysid, AUTOPILOT_COMPONENT))
        self.released = True
        return True

    def counters(self) -> dict[str, int]:
        out = self.links.counters()
        out["uav_airborne_restarts"] = self.airborne_restarts
        return out
