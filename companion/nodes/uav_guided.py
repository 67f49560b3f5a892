"""The guided UAV node: a beta whose own autopilot flies it (``control: guided``).

For position-controlled UAVs (ArduCopter, or ArduPilot heli, in GUIDED): the autopilot closes the
attitude, thrust, velocity and position loops, and the companion turns its field vector into a
velocity setpoint (SET_POSITION_TARGET_LOCAL_NED). The paper's convoy simulation (section 4) flew
notional UAVs the same way; the fuzzy hover controllers stay with :class:`~companion.nodes.uav.
UavNode` (``control: fuzzy``).

Each :meth:`GuidedUavNode.step` (same shape as ``UgvNode`` / ``UavNode``):

1. polls the vehicle link (own telemetry) and the field bus (peers, formations; a peer whose
   HEARTBEAT says multirotor or helicopter is a UAV to avoid);
2. configures the autopilot's streams once it hears it, and again every
   :data:`~companion.nodes.common.STREAM_REQUEST_PERIOD_S` (an autopilot reboot resets them):
   GLOBAL_POSITION_INT at ``guided.position_rate_hz``, GPS_RAW_INT at 1 Hz (the fix check),
   SYS_STATUS at 1 Hz, and the messages this node does not read (ATTITUDE, SCALED_IMU,
   SERVO_OUTPUT_RAW, RC_CHANNELS and the common :data:`~companion.nodes.common.UNREAD_STREAMS`)
   off;
3. sequences the flight (:class:`GuidedPhase`): GUIDED mode and arm (each at most once a second
   until the heartbeat shows it), MAV_CMD_NAV_TAKEOFF to the plan's ``takeoff_altitude_m`` above
   home (where the autopilot armed: the own height minus GLOBAL_POSITION_INT's height above
   home), MISSION once above :data:`MISSION_HEIGHT_FRACTION` of it. A companion (re)started
   while its UAV already flies in GUIDED that high goes straight to MISSION;
4. in MISSION sends, every step, the velocity ``clip(gain * v + v_leader, max_speed)`` with
   ``v`` the total field (eq 12, with ``formation.beyond_paper.centering_gain``'s spring off the
   band's edges, plus eqs 13-16 avoidance of every fresh peer UAV other than the leader,
   positions extrapolated by velocity x age) around the leader's broadcast formation (the
   convoy lead's enclosing ellipse, its centre extrapolated by its velocity x age), or around the
   leader's own position with ``cfg.formation`` when it broadcasts none; ``v_leader`` is the
   broadcast velocity (``guided.feed_forward``). With ``guided.shape_feed_forward`` the ring's
   own motion at the UAV is added too: the velocity that keeps the UAV's place on the ellipse
   (its normalized coordinates ``x_r / a``, ``y_r / b``) as the ellipse turns and stretches,
   ``phi_dot * rot90(p - c) + R(phi) (x_r a_dot / a, y_r b_dot / b)``, with the rates taken
   from successive broadcasts (sender's timestamps) and low-passed over
   :data:`SHAPE_RATE_TAU_S`. With ``guided.lookahead_s`` the avoidance (eqs 13-16) is taken
   between where the UAV and each peer will be that far ahead (each carried by its velocity):
   the autopilot's velocity loop lags ~0.5 s behind the setpoint and the UAVs step at 5 Hz,
   and against that lag the avoidance's steep slope (eq 15, ~2.8 per m at dR_avoid, times
   ``gain``) makes two neighbours ring against each other; predicting their distance is the
   damping (docs/equations.md, "Beyond the paper"). The ring's own field stays where the UAV
   is. With ``guided.closing_decel_mps2`` no fresh peer UAV is closed on faster than the pair
   could brake from at that rate before dR_avoid (:mod:`companion.uav.closing`, half of any
   excess taken off this UAV's setpoint). The vertical velocity steers to the take-off
   altitude. The autopilot's GUID_TIMEOUT
   (3 s) is the receiving side's guard;
   FORMATION stale (past ``leader.timeout_s``) while the leader's position is fresh: the last
   broadcast formation is flown on (its heading, shape and band held, its centre carried at
   its last offset from the leader's position): a convoy's enclosing ellipse is not centred on
   its lead, and the leader's ground track or yaw is not the broadcast heading (at a stop, in a
   turn), so falling back to them would move and spin the ring under the swarm. Before any
   broadcast: ``cfg.formation`` around the leader's position, heading its ground track (its
   yaw when slow);
5. leader stale (past ``leader.timeout_s``): brake and hover in place: a position target at the
   current position and altitude (it does not time out), repeated once a second;
6. broadcasts HEARTBEAT (MAV_TYPE_QUADROTOR) and GLOBAL_POSITION_INT.

Safe exit: :meth:`land_step` switches the autopilot to LAND (which descends and disarms on the
ground); :meth:`landed` is true once it has; :meth:`release` has no RC channels to give back.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from enum import StrEnum
from typing import Any

import numpy as np

from companion.angles import wrap_pi
from companion.formation import FormationParams, field_vector
from companion.link.dialect import hybridswarm as mavlink
from companion.link.fieldbus import RateTimer
from companion.link.transport import MavEndpoint
from companion.link.vehicle import arm_disarm, command_long, set_mode
from companion.nodes.common import (
    AUTOPILOT_COMPONENT,
    HEALTH_STREAMS,
    STREAM_OFF,
    UNREAD_STREAMS,
    NodeLinks,
    track_or_heading,
)
from companion.state import VehicleState
from companion.uav.closing import limit_closing

__all__ = ["FormationInUse", "GuidedOutput", "GuidedPhase", "GuidedUavNode",
           "MISSION_HEIGHT_FRACTION"]

#: the mission starts once the climb reached this fraction of the take-off height
MISSION_HEIGHT_FRACTION = 0.8
#: ground speed (m/s) above which the leader's heading is its ground track
#: low-pass time constant of the ring's turn and stretch rates (s)
SHAPE_RATE_TAU_S = 1.0
#: the rates are not trusted across a gap longer than this between broadcasts (s)
SHAPE_RATE_MAX_GAP_S = 1.0
#: telemetry this node does not read beyond UNREAD_STREAMS: switched off to spare the link
UNUSED_STREAMS = (mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_SCALED_IMU,
                  mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW, mavlink.MAVLINK_MSG_ID_RC_CHANNELS)
#: SET_POSITION_TARGET_LOCAL_NED type_mask: position only (velocity, acceleration, yaw ignored)
POSITION_ONLY_MASK = (mavlink.POSITION_TARGET_TYPEMASK_VX_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_VY_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_VZ_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)
#: velocity only (position, acceleration, yaw and yaw rate ignored)
VELOCITY_ONLY_MASK = (mavlink.POSITION_TARGET_TYPEMASK_X_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_Y_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_Z_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
                      | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE)


class GuidedPhase(StrEnum):
    """Where the node is in its flight; the value is what a log prints."""

    WAIT = "WAIT"  # no valid own position yet
    ARMING = "ARMING"  # GUIDED and arm requested
    TAKEOFF = "TAKEOFF"
    MISSION = "MISSION"
    HOVER = "HOVER"  # in the mission, leader stale: holding position
    LANDING = "LANDING"
    LANDED = "LANDED"


@dataclass(frozen=True, slots=True)
class FormationInUse:
    """The formation a step flew around: ENU ``center`` (2,), ``heading`` rad CCW from east,
    ``params``, ``tangential`` mode, the centre's ``velocity`` (2,) m/s."""

    center: np.ndarray
    heading: float
    params: FormationParams
    tangential: str
    velocity: np.ndarray


@dataclass(frozen=True, slots=True)
class GuidedOutput:
    """One step's result: the phase, the velocity sent (ENU m/s, zeros when none), the field
    vector at the UAV and the formation used (None outside MISSION)."""

    phase: GuidedPhase
    velocity: np.ndarray
    field: np.ndarray
    formation: FormationInUse | None = None


@dataclass(slots=True)
class _Counters:
    steps: int = 0
    velocity_targets: int = 0
    hover_targets: int = 0
    leader_lost: int = 0
    takeoff_commands: int = 0
    mode_commands: int = 0
    arm_commands: int = 0
    land_commands: int = 0
    formations_used: int = 0
    airborne_restarts: int = 0

    def as_dict(self) -> dict[str, int]:
        return {k: int(getattr(self, k)) for k in self.__slots__}


class GuidedUavNode:
    """One guided UAV companion (module docstring). ``step(now)`` is the whole control cycle."""

    def __init__(self, cfg: Any, vehicle: MavEndpoint, bus: MavEndpoint,
                 wall_clock: Callable[[], float]) -> None:
        if cfg.role != "beta" or cfg.leader is None:
            raise ValueError("GuidedUavNode flies a beta with a leader")
        self.cfg = cfg
        self.links = NodeLinks(cfg, vehicle, bus, wall_clock, mavlink.MAV_TYPE_QUADROTOR)
        self.role = cfg.role
        self.leader = int(cfg.leader.sysid)
        self.leader_timeout = float(cfg.leader.timeout_s)
        self.peer_timeout = float(cfg.failsafe.peer_timeout_s)
        self.formation = cfg.formation.to_params()
        self.tangential = str(cfg.formation.tangential)
        #: the spring off the band's edges (docs/equations.md, "Beyond the paper"): 0 is eq 12
        self.centering = float(cfg.formation.beyond_paper.centering_gain)
        g = cfg.guided
        self.gain = float(g.gain)
        self.max_speed = float(g.max_speed_mps)
        self.feed_forward = bool(g.feed_forward)
        self.altitude_gain = float(g.altitude_gain)
        self.max_climb = float(g.max_climb_mps)
        self.lookahead = float(g.lookahead_s)
        self.closing_decel = None if g.closing_decel_mps2 is None else float(g.closing_decel_mps2)
        self.streams = {**UNREAD_STREAMS, **HEALTH_STREAMS,
                        **dict.fromkeys(UNUSED_STREAMS, STREAM_OFF),
                        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 1e6 / float(g.position_rate_hz),
                        mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 1e6}
        self.takeoff_height = float(cfg.flight_plan.takeoff_altitude_m)
        self.command_timer = RateTimer(1.0)
        self.hover_timer = RateTimer(1.0)
        self.phase = GuidedPhase.WAIT
        self.home_z: float | None = None
        self.own = VehicleState()
        self.field = np.zeros(2)
        self.last_output: GuidedOutput | None = None
        self.released = False
        self.counts = _Counters()
        self._params_key: tuple[float, ...] | None = None
        self._params: FormationParams = self.formation
        self.shape_feed_forward = bool(g.shape_feed_forward)
        self._shape_last: tuple[float, float, float, float] | None = None
        self._shape_rates = (0.0, 0.0, 0.0)
        # the last broadcast formation flown and its centre's offset from the leader's position
        self._held: FormationInUse | None = None
        self._held_offset = np.zeros(2)

    @property
    def sysid(self) -> int:
        return self.links.sysid

    @property
    def formation_in_use(self) -> FormationInUse | None:
        """The formation the last step flew around, or None."""
        return None if self.last_output is None else self.last_output.formation

    # ------------------------------------------------------------------ the cycle
    def step(self, now: float) -> GuidedOutput:
        """One control cycle at ``now`` (s)."""
        self.counts.steps += 1
        self._poll(now)
        own = self.own
        self.links.keep_streams(now, self.streams)
        out = self._sequence(now, own)
        self.last_output = out
        self.links.send_heartbeats(now)
        if own.valid and self.links.position_timer.due(now):
            self.links.bus.broadcast_position(own, now)
        return out

    def _poll(self, now: float) -> None:
        links = self.links
        links.poll(now)
        self.own = links.telemetry.state(now)

    def _send_vehicle(self, msg: Any) -> None:
        self.links.vehicle.send(msg)

    def _height(self, own: VehicleState) -> float:
        return float(own.position[2]) - (self.home_z if self.home_z is not None else 0.0)

    def _sequence(self, now: float, own: VehicleState) -> GuidedOutput:
        phase = self.phase
        if phase is GuidedPhase.LANDING:
            return self._landing(now, own)
        if phase is GuidedPhase.LANDED:
            return self._idle()
        if phase is GuidedPhase.WAIT:
            if not own.valid:
                return self._idle()
            self.phase = phase = GuidedPhase.ARMING
        if phase in (GuidedPhase.TAKEOFF, GuidedPhase.MISSION, GuidedPhase.HOVER) \
                and self.links.telemetry.heartbeat_at is not None and not own.armed:
            self.phase = phase = GuidedPhase.ARMING
        if phase is GuidedPhase.ARMING:
            return self._arming(now, own)
        if phase is GuidedPhase.TAKEOFF:
            if self._height(own) >= MISSION_HEIGHT_FRACTION * self.takeoff_height:
                self.phase = GuidedPhase.MISSION
            else:
                if self._height(own) < 0.5 and self.command_timer.due(now):
                    self._takeoff()
                return self._idle()
        return self._mission(now, own)

    def _idle(self) -> GuidedOutput:
        return GuidedOutput(self.phase, np.zeros(3), self.field)

    def _arming(self, now: float, own: VehicleState) -> GuidedOutput:
        if own.mode == "GUIDED" and own.armed:
            # Home is where the autopilot armed: it says how high above it the UAV is, so a
            # companion restarted in flight picks the mission up instead of taking off again.
            above = self.links.telemetry.height_above_home
            self.home_z = float(own.position[2]) - (above if above is not None else 0.0)
            if self._height(own) >= MISSION_HEIGHT_FRACTION * self.takeoff_height:
                self.counts.airborne_restarts += 1
                self.phase = GuidedPhase.MISSION
                return self._idle()
            self.phase = GuidedPhase.TAKEOFF
            if self._height(own) < 0.5:
                self._takeoff()
            self.command_timer.reset()
            self.command_timer.due(now)
            return self._idle()
        if own.valid and self.command_timer.due(now):
            if own.mode != "GUIDED":
                self.counts.mode_commands += 1
                self._send_vehicle(set_mode(self.sysid, AUTOPILOT_COMPONENT,
                                            mavlink.MAV_TYPE_QUADROTOR, "GUIDED"))
            else:
                self.counts.arm_commands += 1
                self._send_vehicle(arm_disarm(self.sysid, AUTOPILOT_COMPONENT, True))
        return self._idle()

    def _takeoff(self) -> None:
        self.counts.takeoff_commands += 1
        self._send_vehicle(command_long(self.sysid, AUTOPILOT_COMPONENT,
                                        mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, 0.0, 0.0, 0.0,
                                        0.0, self.takeoff_height))

    # ------------------------------------------------------------------ mission
    def _formation_params(self, f: Any) -> FormationParams:
        key = (f.r_star, f.gamma, f.kappa, f.dr_in, f.dr_out, f.dr_avoid, f.eps)
        if key != self._params_key:
            self._params = FormationParams.of(f)
            self._params_key = key
        return self._params

    def _leader_formation(self, now: float) -> FormationInUse | None:
        bus = self.links.bus
        f = bus.formation(self.leader, now, self.leader_timeout)
        peer = bus.peers.get(self.leader)
        peer_fresh = peer is not None and peer.age(now) <= self.leader_timeout
        if f is not None:
            if f.velocity is not None:
                vel = np.asarray(f.velocity, dtype=float)[:2]
            elif peer_fresh and peer is not None:
                vel = np.asarray(peer.velocity, dtype=float)[:2]
            else:
                vel = np.zeros(2)
            age = min(max(f.age(now), 0.0), self.leader_timeout)
            center = np.asarray(f.center, dtype=float)[:2] + vel * age
            if self.shape_feed_forward:
                self._track_shape(f)
            used = FormationInUse(center, float(f.heading), self._formation_params(f),
                                  f.tangential, vel)
            self._held = used
            if peer_fresh and peer is not None:
                self._held_offset = center - self._leader_position(now, peer)
            return used
        if peer_fresh and peer is not None:
            vel = np.asarray(peer.velocity, dtype=float)[:2]
            position = self._leader_position(now, peer)
            held = self._held
            self._shape_rates = (0.0, 0.0, 0.0)
            if held is not None:
                return FormationInUse(position + self._held_offset, held.heading, held.params,
                                      held.tangential, vel)
            return FormationInUse(position, track_or_heading(vel, None, peer.heading),
                                  self.formation, self.tangential, vel)
        return None

    def _leader_position(self, now: float, peer: Any) -> np.ndarray:
        """The leader's horizontal position, extrapolated by its velocity over its age."""
        vel = np.asarray(peer.velocity, dtype=float)[:2]
        age = min(max(peer.age(now), 0.0), self.leader_timeout)
        return np.asarray(peer.position, dtype=float)[:2] + vel * age

    def _track_shape(self, f: Any) -> None:
        """Update the low-passed turn and stretch rates of the leader's ellipse from ``f``."""
        sample = (float(f.sent_time), float(f.heading), float(f.r_star),
                  float(f.r_star) / float(f.gamma))
        last = self._shape_last
        if last is not None and sample[0] == last[0]:
            return
        self._shape_last = sample
        if last is None:
            return
        dt = sample[0] - last[0]
        if not 0.0 < dt <= SHAPE_RATE_MAX_GAP_S:
            self._shape_rates = (0.0, 0.0, 0.0)
            return
        dphi = wrap_pi(sample[1] - last[1])
        raw = (dphi / dt, (sample[2] - last[2]) / dt, (sample[3] - last[3]) / dt)
        k = 1.0 - math.exp(-dt / SHAPE_RATE_TAU_S)
        self._shape_rates = tuple(r + k * (x - r) for r, x in
                                  zip(self._shape_rates, raw, strict=True))

    def _shape_velocity(self, xy: np.ndarray, target: FormationInUse) -> tuple[float, float]:
        """The velocity that keeps ``xy``'s place on the turning, stretching ring."""
        phi_dot, a_dot, b_dot = self._shape_rates
        dx, dy = float(xy[0] - target.center[0]), float(xy[1] - target.center[1])
        c, s = math.cos(target.heading), math.sin(target.heading)
        xr, yr = c * dx + s * dy, -s * dx + c * dy
        a = target.params.r_star
        b = a / target.params.gamma
        ur, vr = xr * a_dot / a, yr * b_dot / b
        return (-phi_dot * dy + c * ur - s * vr, phi_dot * dx + s * ur + c * vr)

    def _peer_uavs(self, now: float) -> np.ndarray:
        """The fresh peer UAVs but the leader, one row each: ``(x, y, vx, vy, age)``, the last
        heard position and velocity and the age (at most the peer timeout) to carry them over."""
        rows = []
        limit = self.peer_timeout
        for p in self.links.bus.peers.fresh(now, limit):
            if p.sysid in self.links.uav_peers and p.sysid != self.leader:
                rows.append((p.position[0], p.position[1], p.velocity[0], p.velocity[1],
                             min(max(p.age(now), 0.0), limit)))
        return np.array(rows, dtype=float).reshape(-1, 5)

    def _neighbors(self, peers: np.ndarray, own_velocity: np.ndarray) -> np.ndarray | None:
        """The peer UAVs (:meth:`_peer_uavs`) for the avoidance: carried forward by their
        velocity over their age; with the look-ahead, where they will be relative to this UAV
        that much later (each peer by its velocity, less this UAV's own motion)."""
        if not len(peers):
            return None
        ahead = self.lookahead
        carry = (peers[:, 4] + ahead)[:, None]
        return peers[:, :2] + peers[:, 2:4] * carry - own_velocity * ahead

    def _mission(self, now: float, own: VehicleState) -> GuidedOutput:
        if not own.valid:
            return self._hover(now, own)
        target = self._leader_formation(now)
        if target is None:
            return self._hover(now, own)
        if self.phase is GuidedPhase.HOVER:
            self.phase = GuidedPhase.MISSION
        self.counts.formations_used += 1
        xy = np.asarray(own.position, dtype=float)[:2]
        peers = self._peer_uavs(now)
        vec = field_vector(xy, target.center, target.heading, target.params,
                           self._neighbors(peers, np.asarray(own.velocity, dtype=float)[:2]),
                           tangential=target.tangential, centering=self.centering)
        self.field = np.asarray(vec, dtype=float).reshape(2)
        vx = self.gain * float(self.field[0])
        vy = self.gain * float(self.field[1])
        if self.feed_forward:
            vx += float(target.velocity[0])
            vy += float(target.velocity[1])
        if self.shape_feed_forward:
            sx, sy = self._shape_velocity(xy, target)
            vx += sx
            vy += sy
        if self.closing_decel is not None and len(peers):
            now_xy = peers[:, :2] + peers[:, 2:4] * peers[:, 4:5]
            vx, vy = (float(c) for c in limit_closing(
                np.array((vx, vy)), xy, now_xy, peers[:, 2:4], float(target.params.dr_avoid),
                self.closing_decel))
        speed = math.hypot(vx, vy)
        if speed > self.max_speed:
            k = self.max_speed / speed
            vx, vy = vx * k, vy * k
        assert self.home_z is not None
        dz = self.home_z + self.takeoff_height - float(own.position[2])
        vz = min(max(self.altitude_gain * dz, -self.max_climb), self.max_climb)
        velocity = np.array([vx, vy, vz])
        self._send_vehicle(self._velocity_target(now, velocity))
        self.counts.velocity_targets += 1
        return GuidedOutput(self.phase, velocity, self.field, target)

    def _velocity_target(self, now: float, v: np.ndarray) -> Any:
        return mavlink.MAVLink_set_position_target_local_ned_message(
            self.links.bus.time_boot_ms(now), self.sysid, AUTOPILOT_COMPONENT,
            mavlink.MAV_FRAME_LOCAL_NED, VELOCITY_ONLY_MASK, 0.0, 0.0, 0.0,
            float(v[1]), float(v[0]), -float(v[2]), 0.0, 0.0, 0.0, 0.0, 0.0)

    def _hover(self, now: float, own: VehicleState) -> GuidedOutput:
        """Leader (or own position) lost: hold position at the mission altitude."""
        if self.phase is not GuidedPhase.HOVER:
            self.phase = GuidedPhase.HOVER
            self.counts.leader_lost += 1
            self.hover_timer.reset()
        if own.valid and self.hover_timer.due(now):
            assert self.home_z is not None
            p = np.asarray(own.position, dtype=float)
            up = self.home_z + self.takeoff_height
            self._send_vehicle(mavlink.MAVLink_set_position_target_local_ned_message(
                self.links.bus.time_boot_ms(now), self.sysid, AUTOPILOT_COMPONENT,
                mavlink.MAV_FRAME_LOCAL_NED, POSITION_ONLY_MASK, float(p[1]), float(p[0]), -up,
                0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0))
            self.counts.hover_targets += 1
        return self._idle()

    # ------------------------------------------------------------------ safe exit
    def land_step(self, now: float) -> GuidedOutput:
        """One step of the exit sequence: LAND (the autopilot descends and disarms)."""
        if self.phase is not GuidedPhase.LANDED and self.phase is not GuidedPhase.LANDING:
            on_ground = self.phase in (GuidedPhase.WAIT, GuidedPhase.ARMING)
            self.phase = GuidedPhase.LANDED if on_ground and not self.own.armed \
                else GuidedPhase.LANDING
            self.command_timer.reset()
        return self.step(now)

    def _landing(self, now: float, own: VehicleState) -> GuidedOutput:
        if own.mode == "LAND" and not own.armed:
            self.phase = GuidedPhase.LANDED
            return self._idle()
        if not own.armed and self.links.telemetry.heartbeat_at is not None \
                and self._height(own) < 0.5:
            self.phase = GuidedPhase.LANDED
            return self._idle()
        if own.mode != "LAND" and self.command_timer.due(now):
            self.counts.land_commands += 1
            self._send_vehicle(set_mode(self.sysid, AUTOPILOT_COMPONENT,
                                        mavlink.MAV_TYPE_QUADROTOR, "LAND"))
        return self._idle()

    def landed(self) -> bool:
        """Down and disarmed (or never flew)."""
        return self.phase is GuidedPhase.LANDED

    def release(self) -> bool:
        """The guided node overrides no RC channel, so there is nothing to give back; marks the
        node released once it has landed. Returns whether it is (now) released."""
        if self.released or not self.landed():
            return False
        self.released = True
        return True

    def counters(self) -> dict[str, int]:
        out = self.links.counters()
        out.update({f"guided_{k}": v for k, v in self.counts.as_dict().items()})
        return out
