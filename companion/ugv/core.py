"""The UGV companion core: one truck's brain, pure (no I/O, no clock reads).

The daemon shell (or the lockstep world) calls :meth:`UgvCore.step` at a fixed rate with ``now``,
the truck's own state from its autopilot, the peer table's latest states and the latest formation
broadcast, and sends the returned :class:`~companion.ugv.drive.DriveCommand` to the autopilot
(RC_CHANNELS_OVERRIDE or SET_POSITION_TARGET_LOCAL_NED, see :mod:`companion.ugv.drive`) and, for a
convoy lead, the returned formation to the field bus.

Roles (docs/architecture.md, "Roles"):

* ``beta``: the total field ``v = v_form + v_avoid`` (docs/equations.md, second eq 12 and eqs
  13-16) at the truck's position, around the leader's broadcast formation, or around the leader's
  own position with the configured formation when the leader broadcasts none. ``phi`` is the
  broadcast heading, or else the leader's ground track when it moves (smoothed velocity above a
  threshold, with hysteresis), or else its heading. The leader's velocity is added as
  feed-forward. Avoided: every fresh peer except the truck itself and the leader (the leader of
  a UGV swarm is a UAV in the air), or only ``avoid_sysids`` when configured.
* ``convoy``: pure pursuit along the road polyline at ``convoy_speed_mps``, stopping at its end.
  The convoy lead also computes the ellipse enclosing itself and its fresh ``members``
  (``enclosing_ellipse`` of companion.formation) and returns it as the formation to broadcast
  (semi-axes -> ``R*``, ``gamma`` by ``FormationParams.from_axes``, eq 5).

Failsafes: no valid own position, an implausible jump of the own fix (GPS gate: the truck
carries on by dead reckoning from its last good fix and Doppler velocity for
``gps_dead_reckon_s``, then holds), or (beta) a
leader silent for longer than ``leader_timeout``: brake to a stop, wheels straight, and hold until
the cause clears.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any

import numpy as np

from companion.formation import TANGENTIAL_MODES, FormationParams, enclosing_ellipse, field_vector
from companion.state import PeerState, VehicleState
from companion.ugv.drive import DriveCommand, DriveParams, drive_command, wrap_angle
from companion.ugv.path import Polyline

__all__ = [
    "FormationTarget",
    "UgvCore",
    "UgvCoreParams",
    "UgvCounters",
    "UgvOutput",
    "UgvState",
]


def _vec2(v: object) -> np.ndarray:
    if isinstance(v, np.ndarray) and v.dtype == np.float64 and v.ndim == 1 and v.shape[0] >= 2:
        return v[:2].copy()
    a = np.asarray(v, dtype=float).reshape(-1)
    if a.shape[0] < 2:
        raise ValueError(f"expected a 2-D (or 3-D) vector, got shape {a.shape}")
    return a[:2].copy()


def _hypot2(v: np.ndarray) -> float:
    """``|v|`` of a 2-vector in plain math (numpy's call overhead is most of a scalar hypot)."""
    return math.hypot(v[0], v[1])


def _finite(v: np.ndarray) -> bool:
    return all(math.isfinite(x) for x in v.tolist())


@dataclass(frozen=True, slots=True)
class FormationTarget:
    """A formation as broadcast on the field bus (the dialect's FORMATION message), in ENU.

    ``center`` (2,) m, ``heading`` phi rad CCW from east, ``params`` the ring and bands,
    ``tangential`` one of ``rear front cw ccw none``, ``velocity`` (2,) m/s of the centre (zeros
    when the sender gives none), ``leader`` the sender's system id, ``seq`` its counter and
    ``received_at`` the receiver's time (the sender's own time for a formation it computed),
    ``enclosing`` set for a convoy's enclosing ellipse (the dialect's ENCLOSING_ELLIPSE flag).
    """

    center: np.ndarray
    heading: float
    params: FormationParams
    tangential: str = "rear"
    velocity: np.ndarray = field(default_factory=lambda: np.zeros(2))
    leader: int = 0
    seq: int = 0
    received_at: float = 0.0
    enclosing: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "center", _vec2(self.center))
        object.__setattr__(self, "velocity", _vec2(self.velocity))
        object.__setattr__(self, "heading", float(self.heading))
        if self.tangential not in TANGENTIAL_MODES:
            raise ValueError(
                f"tangential must be one of {TANGENTIAL_MODES}, got {self.tangential!r}"
            )

    def age(self, now: float) -> float:
        return now - self.received_at

    @classmethod
    def from_broadcast(cls, msg: Any) -> FormationTarget:
        """From a received ``companion.link.fieldbus.FormationBroadcast`` (duck-typed): its
        ``center heading r_star gamma kappa dr_in dr_out dr_avoid eps tangential velocity
        leader_sysid seq received_at enclosing``; a ``velocity`` of None becomes zeros."""
        params = FormationParams.of(msg)
        velocity = np.zeros(2) if msg.velocity is None else msg.velocity
        return cls(
            center=msg.center,
            heading=msg.heading,
            params=params,
            tangential=msg.tangential,
            velocity=velocity,
            leader=int(msg.leader_sysid),
            seq=int(msg.seq),
            received_at=float(msg.received_at),
            enclosing=bool(getattr(msg, "enclosing", False)),
        )


class UgvState(StrEnum):
    """What the core is doing; the value is what a log prints."""

    FORMATION = "FORMATION"
    SETTLED = "SETTLED"
    CONVOY = "CONVOY"
    CONVOY_DONE = "CONVOY_DONE"
    HOLD_LEADER_LOST = "HOLD_LEADER_LOST"
    HOLD_NO_POSITION = "HOLD_NO_POSITION"
    HOLD_GPS_JUMP = "HOLD_GPS_JUMP"

    @property
    def holding(self) -> bool:
        return self.value.startswith("HOLD_")


@dataclass(frozen=True, slots=True)
class UgvCounters:
    """Monotonic counters since the core was made (a snapshot per step)."""

    steps: int = 0
    hold_steps: int = 0
    leader_lost: int = 0
    no_position: int = 0
    gps_rejected: int = 0
    gps_reacquired: int = 0
    gps_dead_reckoned: int = 0
    formations_used: int = 0
    formations_ignored: int = 0
    formations_broadcast: int = 0

    def as_dict(self) -> dict[str, int]:
        return dataclasses.asdict(self)


@dataclass(frozen=True, slots=True)
class UgvOutput:
    """One step's result.

    ``field_vector`` is the total field at the truck (zeros when holding or in convoy role);
    ``formation`` is the formation the truck drove around (beta) or None;
    ``formation_to_broadcast`` is set for a convoy lead with a valid position.
    """

    command: DriveCommand
    state: UgvState
    field_vector: np.ndarray
    formation_to_broadcast: FormationTarget | None
    counters: UgvCounters
    formation: FormationTarget | None = None
    position: np.ndarray | None = None


@dataclass(frozen=True, slots=True)
class UgvCoreParams:
    """Everything the core needs, already validated (companion.config builds it from YAML).

    Common: ``sysid``, ``role`` (``beta`` | ``convoy``), ``drive``; the GPS gate rejects a fix
    farther than ``gps_max_speed_mps * dt + gps_margin_m`` from the last accepted one and accepts
    a new track after ``gps_confirm_fixes`` consecutive mutually plausible fixes (30: 3 s of the
    autopilot's 10 Hz position, longer than a multipath glitch lasts).

    Beta: ``leader_sysid``; ``formation`` and ``tangential`` used around the leader's position when
    it broadcasts no formation; ``leader_timeout`` (s) past which the leader (its position and
    its formation) counts as lost; ``peer_timeout`` (s) for avoidance; ``avoid_sysids`` (None:
    every fresh peer but the leader); ``track_speed_mps`` / ``track_tau_s``: phi follows the
    leader's ground track (velocity low-passed with time constant ``track_tau_s``) above this
    speed, its heading below half of it; ``feed_forward_gain``; ``extrapolate`` positions by
    velocity times age.

    Convoy: ``waypoints`` (M, 2) road; ``convoy_speed_mps``; ``convoy_lookahead_m``;
    ``goal_tolerance_m``; ``convoy_lead``; ``members`` (system ids of the other convoy trucks);
    ``clearance_m`` and ``min_semi_axis_m`` of the enclosing ellipse; ``broadcast_tangential``;
    the broadcast formation takes ``kappa``, band widths, ``dr_avoid`` and ``eps`` from
    ``formation``.
    """

    sysid: int
    role: str = "beta"
    drive: DriveParams = field(default_factory=DriveParams)
    formation: FormationParams = field(default_factory=FormationParams.table1)
    tangential: str = "rear"
    leader_sysid: int | None = None
    leader_timeout: float = 1.0
    peer_timeout: float = 1.0
    avoid_sysids: frozenset[int] | None = None
    track_speed_mps: float = 0.3
    track_tau_s: float = 1.0
    feed_forward_gain: float = 1.0
    extrapolate: bool = True
    gps_max_speed_mps: float = 12.0
    gps_margin_m: float = 5.0
    gps_confirm_fixes: int = 30
    gps_dead_reckon_s: float = 2.0
    waypoints: tuple[tuple[float, float], ...] = ()
    convoy_speed_mps: float = 1.5
    convoy_lookahead_m: float = 3.0
    goal_tolerance_m: float = 1.0
    convoy_lead: bool = False
    members: tuple[int, ...] = ()
    clearance_m: float = 2.0
    min_semi_axis_m: float = 3.0
    broadcast_tangential: str = "rear"

    def __post_init__(self) -> None:
        if self.role not in ("beta", "convoy"):
            raise ValueError(f"role must be 'beta' or 'convoy', got {self.role!r}")
        for name in ("tangential", "broadcast_tangential"):
            if getattr(self, name) not in TANGENTIAL_MODES:
                raise ValueError(f"{name} must be one of {TANGENTIAL_MODES}")
        if self.role == "beta" and self.leader_sysid is None:
            raise ValueError("role beta needs leader_sysid")
        if self.role == "convoy" and len(self.waypoints) < 2:
            raise ValueError("role convoy needs at least two waypoints")
        positive = (
            "leader_timeout",
            "peer_timeout",
            "track_speed_mps",
            "track_tau_s",
            "gps_max_speed_mps",
            "convoy_speed_mps",
            "convoy_lookahead_m",
            "goal_tolerance_m",
            "min_semi_axis_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("gps_margin_m", "clearance_m", "feed_forward_gain", "gps_dead_reckon_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.gps_confirm_fixes < 1:
            raise ValueError("gps_confirm_fixes must be >= 1")
        object.__setattr__(
            self, "waypoints", tuple((float(x), float(y)) for x, y in self.waypoints)
        )
        object.__setattr__(self, "members", tuple(int(m) for m in self.members))
        if self.avoid_sysids is not None:
            object.__setattr__(self, "avoid_sysids", frozenset(int(s) for s in self.avoid_sysids))

    @classmethod
    def from_config(
        cls, cfg: Any, to_enu: Callable[[float, float], tuple[float, float]] | None = None
    ) -> UgvCoreParams:
        """Build the core's params from a ``companion.config.UgvConfig`` (duck-typed).

        Mapping: ``vehicle.sysid``, ``role``, ``drive.to_params()``, ``formation.to_params()`` and
        ``formation.tangential`` (also the convoy lead's broadcast mode), ``leader.sysid`` /
        ``leader.timeout_s``, ``failsafe.peer_timeout_s``, ``failsafe.gps_max_jump_m`` (the GPS
        gate's margin), ``convoy.waypoints`` / ``speed_mps`` / ``lead`` / ``members`` /
        ``clearance_m`` / ``min_semi_axis_m``. ``to_enu(lat, lon) -> (x, y)`` converts
        geodetic waypoints (the link's ``GeoFrame``); without it they are an error.
        """
        kw: dict[str, Any] = {"sysid": int(cfg.vehicle.sysid), "role": str(cfg.role)}
        kw["drive"] = cfg.drive.to_params()
        if cfg.formation is not None:
            kw["formation"] = cfg.formation.to_params()
            kw["tangential"] = kw["broadcast_tangential"] = str(cfg.formation.tangential)
        if cfg.leader is not None:
            kw["leader_sysid"] = int(cfg.leader.sysid)
            kw["leader_timeout"] = float(cfg.leader.timeout_s)
        kw["peer_timeout"] = float(cfg.failsafe.peer_timeout_s)
        kw["gps_margin_m"] = float(cfg.failsafe.gps_max_jump_m)
        if cfg.convoy is not None:
            c = cfg.convoy
            road = []
            for wp in c.waypoints:
                if wp.is_geodetic:
                    if to_enu is None:
                        raise ValueError("geodetic convoy waypoints need a to_enu conversion")
                    road.append(tuple(float(v) for v in to_enu(wp.lat, wp.lon)[:2]))
                else:
                    road.append((float(wp.x), float(wp.y)))
            kw.update(
                waypoints=tuple(road),
                convoy_speed_mps=float(c.speed_mps),
                convoy_lead=bool(c.lead),
                members=tuple(int(m) for m in c.members),
                clearance_m=float(c.clearance_m),
                min_semi_axis_m=float(c.min_semi_axis_m),
            )
        return cls(**kw)


class _GpsGate:
    """Rejects own fixes no truck could reach from the last accepted one.

    A fix is plausible when ``|p - p_ref| <= max_speed * (now - t_ref) + margin``. After a
    rejection the gate holds until ``confirm`` consecutive new fixes agree with each other (a
    genuine relocation, e.g. the receiver re-converging) or one agrees with the old track again.
    """

    def __init__(self, max_speed: float, margin: float, confirm: int) -> None:
        self.max_speed = max_speed
        self.margin = margin
        self.confirm = confirm
        self.ref: np.ndarray | None = None
        self.ref_time = 0.0
        self.cand: np.ndarray | None = None
        self.cand_time = 0.0
        self.cand_key: tuple[float, float, float] | None = None
        self.cand_count = 0
        self.rejected = 0
        self.reacquired = 0

    def _plausible(self, p: np.ndarray, ref: np.ndarray, dt: float) -> bool:
        return _hypot2(p - ref) <= self.max_speed * max(dt, 0.0) + self.margin

    def check(self, now: float, p: np.ndarray, fix_time: float) -> bool:
        """True when ``p`` may be used; updates the reference track."""
        if self.ref is None or self._plausible(p, self.ref, now - self.ref_time):
            self.ref, self.ref_time = p, now
            self.cand, self.cand_key, self.cand_count = None, None, 0
            return True
        key = (float(fix_time), float(p[0]), float(p[1]))
        if key != self.cand_key:
            self.rejected += 1
            if self.cand is not None and self._plausible(p, self.cand, now - self.cand_time):
                self.cand_count += 1
            else:
                self.cand_count = 1
            self.cand, self.cand_time, self.cand_key = p, now, key
        if self.cand_count >= self.confirm:
            self.reacquired += 1
            self.ref, self.ref_time = p, now
            self.cand, self.cand_key, self.cand_count = None, None, 0
            return True
        return False

    def dead_reckon(self, now: float, velocity: np.ndarray, limit: float) -> np.ndarray | None:
        """The last accepted fix carried forward by ``velocity`` (the receiver's Doppler velocity,
        which a multipath position jump leaves alone), for at most ``limit`` seconds."""
        if self.ref is None or now - self.ref_time > limit:
            return None
        return self.ref + velocity[:2] * (now - self.ref_time)

    def reset(self) -> None:
        self.ref = None
        self.cand, self.cand_key, self.cand_count = None, None, 0


class UgvCore:
    """One truck's companion core; see the module docstring for the behaviour."""

    def __init__(self, params: UgvCoreParams) -> None:
        self.params = params
        self._gate = _GpsGate(
            params.gps_max_speed_mps, params.gps_margin_m, params.gps_confirm_fixes
        )
        self._settled = False
        self._state = UgvState.CONVOY if params.role == "convoy" else UgvState.FORMATION
        self._last_now: float | None = None
        self._track_vel: np.ndarray | None = None
        self._track_on = False
        self._road = Polyline(np.array(params.waypoints)) if params.role == "convoy" else None
        # The road speed is set by the role, not by a field: no dead band on the road.
        self._road_drive = dataclasses.replace(params.drive, dead_band=0.0, dead_band_exit=0.0)
        self._s = 0.0
        self._s_started = False
        self._done = False
        self._seq = 0
        self._counts: dict[str, int] = UgvCounters().as_dict()
        self._used_pos: np.ndarray | None = None

    @property
    def state(self) -> UgvState:
        return self._state

    @property
    def road(self) -> Polyline | None:
        """The convoy road (None for a beta)."""
        return self._road

    @property
    def progress_m(self) -> float:
        """Arc length travelled along the convoy road (0 for a beta)."""
        return self._s

    def _count(self, name: str) -> None:
        self._counts[name] += 1

    def _output(
        self,
        cmd: DriveCommand,
        state: UgvState,
        vec: np.ndarray | None = None,
        broadcast: FormationTarget | None = None,
        used: FormationTarget | None = None,
    ) -> UgvOutput:
        if state.holding:
            self._count("hold_steps")
            if state != self._state:
                if state == UgvState.HOLD_LEADER_LOST:
                    self._count("leader_lost")
                elif state == UgvState.HOLD_NO_POSITION:
                    self._count("no_position")
        self._state = state
        field_vec = np.zeros(2) if vec is None else vec
        self._counts["gps_rejected"] = self._gate.rejected
        self._counts["gps_reacquired"] = self._gate.reacquired
        c = UgvCounters(**self._counts)
        return UgvOutput(cmd, state, field_vec, broadcast, c, used, self._used_pos)

    def step(
        self,
        now: float,
        own: VehicleState,
        peers: Mapping[int, PeerState] | Iterable[PeerState],
        formation: Any = None,
    ) -> UgvOutput:
        """One control step at time ``now`` (s); pure apart from the core's own filter state.

        ``peers``: a mapping sysid -> PeerState or an iterable of PeerState (``PeerTable.all()``);
        the truck's own sysid is skipped. ``formation``: a :class:`FormationTarget`, a received
        ``FormationBroadcast`` (converted by :meth:`FormationTarget.from_broadcast`) or None.
        """
        if not isinstance(peers, Mapping):
            peers = {q.sysid: q for q in peers}
        if formation is not None and not isinstance(formation, FormationTarget):
            formation = FormationTarget.from_broadcast(formation)
        dt = 0.0 if self._last_now is None else max(now - self._last_now, 0.0)
        self._last_now = now
        self._count("steps")
        pos = np.asarray(own.position, dtype=float).reshape(-1)[:2]
        self._used_pos = None
        if not own.valid or not _finite(pos) or not math.isfinite(own.heading):
            self._settled = False
            return self._output(DriveCommand.stop(), UgvState.HOLD_NO_POSITION)
        if not self._gate.check(now, pos.copy(), own.time):
            velocity = np.asarray(own.velocity, dtype=float).reshape(-1)
            carried = self._gate.dead_reckon(now, velocity, self.params.gps_dead_reckon_s)
            if carried is None:
                self._settled = False
                return self._output(DriveCommand.stop(), UgvState.HOLD_GPS_JUMP)
            self._count("gps_dead_reckoned")
            pos = carried
        self._used_pos = pos
        if self.params.role == "convoy":
            return self._convoy(now, pos, own, peers)
        return self._beta(now, dt, pos, own, peers, formation)

    def _fresh(self, now: float, peer: PeerState | None, timeout: float) -> bool:
        return peer is not None and peer.age(now) <= timeout

    def _peer_xy(self, now: float, peer: PeerState) -> np.ndarray:
        p = _vec2(peer.position)
        if self.params.extrapolate:
            age = min(max(peer.age(now), 0.0), self.params.peer_timeout)
            p = p + _vec2(peer.velocity) * age
        return p

    def _leader_phi(self, dt: float, leader: PeerState) -> float:
        """phi from the leader's ground track when it moves, else its heading ("Frames")."""
        v = _vec2(leader.velocity)
        if self._track_vel is None:
            self._track_vel = v
        else:
            a = 1.0 - math.exp(-dt / self.params.track_tau_s)
            self._track_vel = self._track_vel + a * (v - self._track_vel)
        speed = _hypot2(self._track_vel)
        thr = self.params.track_speed_mps
        self._track_on = speed > (0.5 * thr if self._track_on else thr)
        if self._track_on:
            return math.atan2(self._track_vel[1], self._track_vel[0])
        return float(wrap_angle(leader.heading))

    def _beta(
        self,
        now: float,
        dt: float,
        pos: np.ndarray,
        own: VehicleState,
        peers: Mapping[int, PeerState],
        formation: FormationTarget | None,
    ) -> UgvOutput:
        p = self.params
        lid = p.leader_sysid
        leader = peers.get(lid) if lid is not None else None
        leader_fresh = self._fresh(now, leader, p.leader_timeout)
        if formation is not None and formation.leader != lid:
            self._count("formations_ignored")
            formation = None
        form_fresh = formation is not None and formation.age(now) <= p.leader_timeout
        phi_track = self._leader_phi(dt, leader) if leader_fresh and leader is not None else 0.0
        if form_fresh and formation is not None:
            self._count("formations_used")
            center = formation.center
            if p.extrapolate:
                age = min(max(formation.age(now), 0.0), p.leader_timeout)
                center = center + formation.velocity * age
            target = dataclasses.replace(formation, center=center)
        elif leader_fresh and leader is not None:
            target = FormationTarget(
                center=self._peer_xy(now, leader),
                heading=phi_track,
                params=p.formation,
                tangential=p.tangential,
                velocity=_vec2(leader.velocity),
                leader=leader.sysid,
                seq=0,
                received_at=leader.received_at,
            )
        else:
            self._track_vel = None
            self._track_on = False
            self._settled = False
            return self._output(DriveCommand.stop(), UgvState.HOLD_LEADER_LOST)

        others = [
            self._peer_xy(now, q)
            for sid, q in peers.items()
            if sid != p.sysid
            and sid != lid
            and (p.avoid_sysids is None or sid in p.avoid_sysids)
            and self._fresh(now, q, p.peer_timeout)
        ]
        neighbors = np.array(others).reshape(-1, 2)
        vec = field_vector(
            pos,
            target.center,
            target.heading,
            target.params,
            neighbors,
            tangential=target.tangential,
        )
        ff = p.feed_forward_gain * target.velocity
        cmd = drive_command(vec, own.heading, p.drive, feed_forward=ff, settled=self._settled)
        self._settled = bool(cmd.settled)
        state = UgvState.SETTLED if self._settled else UgvState.FORMATION
        return self._output(cmd, state, vec, used=target)

    def _convoy(
        self, now: float, pos: np.ndarray, own: VehicleState, peers: Mapping[int, PeerState]
    ) -> UgvOutput:
        p = self.params
        road = self._road
        assert road is not None
        window = math.inf if not self._s_started else 4.0 * p.convoy_lookahead_m
        self._s = road.project(pos, self._s, window)
        self._s_started = True
        end = road.points[-1]
        remaining = min(road.length - self._s, _hypot2(end - pos))
        if remaining <= p.goal_tolerance_m:
            self._done = True
        if self._done:
            cmd = DriveCommand.stop()
            state = UgvState.CONVOY_DONE
        else:
            aim = road.point_at(self._s + p.convoy_lookahead_m)
            to_aim = aim - pos
            dist = _hypot2(to_aim)
            if dist < 1e-6:
                to_aim, dist = np.array([math.cos(own.heading), math.sin(own.heading)]), 1.0
            ramp = min(max(remaining / (2.0 * p.convoy_lookahead_m), 0.25), 1.0)
            velocity = to_aim / dist * p.convoy_speed_mps * ramp
            cmd = drive_command(
                np.zeros(2), own.heading, self._road_drive, feed_forward=velocity, lookahead_m=dist
            )
            state = UgvState.CONVOY
        broadcast = self._convoy_formation(now, pos, own, peers) if p.convoy_lead else None
        return self._output(cmd, state, None, broadcast)

    def _convoy_formation(
        self, now: float, pos: np.ndarray, own: VehicleState, peers: Mapping[int, PeerState]
    ) -> FormationTarget:
        """Ellipse enclosing the lead and its fresh members -> the formation to broadcast.

        Heading: the convoy's mean velocity when it moves, else the road's direction at the lead.
        Semi-axes ``a`` (along the heading) and ``b`` give ``R* = a``, ``gamma = a/b`` (eq 5).
        """
        p = self.params
        pts = [pos]
        vels = [_vec2(own.velocity)]
        for sid in p.members:
            q = peers.get(sid)
            if sid != p.sysid and self._fresh(now, q, p.peer_timeout) and q is not None:
                pts.append(self._peer_xy(now, q))
                vels.append(_vec2(q.velocity))
        n = len(vels)
        velocity = np.array((sum(v[0] for v in vels) / n, sum(v[1] for v in vels) / n))
        if _hypot2(velocity) > p.track_speed_mps:
            heading = math.atan2(velocity[1], velocity[0])
        else:
            assert self._road is not None
            heading = self._road.heading_at(self._s)
        ell = enclosing_ellipse(np.array(pts), heading, p.clearance_m, p.min_semi_axis_m)
        params = ell.params(p.formation)
        self._seq = (self._seq + 1) % 65536
        self._count("formations_broadcast")
        return FormationTarget(
            center=np.asarray(ell.center, dtype=float),
            heading=float(ell.heading),
            params=params,
            tangential=p.broadcast_tangential,
            velocity=velocity,
            leader=p.sysid,
            seq=self._seq,
            received_at=now,
            enclosing=True,
        )
