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

Failsafes: no valid own position, an implausible own fix (:mod:`companion.ugv.gps_gate`: the
truck carries on by dead reckoning on its reported velocity for ``gps_dead_reckon_s``, then
holds), or (beta) a
leader silent for longer than ``leader_timeout``: brake to a stop, wheels straight, and hold until
the cause clears.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np

from companion.formation import (
    PAPER,
    TANGENTIAL_MODES,
    BeyondPaper,
    FieldConstants,
    FormationParams,
    approach_stretch,
    enclosing_ellipse,
    field_at,
    field_constants,
    pair_margin,
)
from companion.formation.heading import HeadingHold, TurnRate
from companion.state import PeerState, VehicleState
from companion.ugv.drive import DriveCommand, DriveParams, drive_one, wrap_one
from companion.ugv.gps_gate import GpsGate
from companion.ugv.path import Polyline

__all__ = [
    "CONVOY_HEADINGS",
    "FormationTarget",
    "UgvCore",
    "UgvCoreParams",
    "UgvCounters",
    "UgvOutput",
    "UgvState",
]


_F64 = np.dtype(np.float64)
#: where the convoy lead's ellipse heading comes from (UgvCoreParams.convoy_heading)
CONVOY_HEADINGS = ("velocity", "axis")
#: time constant of the ring's turn-rate estimate (s): a few of the leader's 5 Hz broadcasts
TURN_RATE_TAU_S = 0.5
#: the turn rate the feed-forward takes at most without a heading rate limit (rad/s, 20 deg/s)
MAX_TURN_RATE = math.radians(20.0)


def _xy(v: object) -> tuple[float, float]:
    """The first two components of a 2-D (or 3-D) vector as plain floats.

    The core works on plain floats: numpy's per-call overhead on 2-vectors would be most of a
    step (docs/performance.md, "What was optimised").
    """
    if type(v) is np.ndarray and v.dtype is _F64 and v.ndim == 1:
        a = v.tolist()
    else:
        a = np.asarray(v, dtype=float).reshape(-1).tolist()
    if len(a) < 2:
        raise ValueError(f"expected a 2-D (or 3-D) vector, got {len(a)} component(s)")
    return a[0], a[1]


def _vec2(v: object) -> np.ndarray:
    return np.array(_xy(v))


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
    def _trusted(
        cls,
        center: np.ndarray,
        heading: float,
        params: FormationParams,
        tangential: str,
        velocity: np.ndarray,
        leader: int,
        seq: int,
        received_at: float,
        enclosing: bool,
    ) -> FormationTarget:
        """A target from values the core derived itself (float (2,) arrays, a float heading, a
        known ``tangential`` mode), without copying or checking them again."""
        t = object.__new__(cls)
        for name, value in (
            ("center", center),
            ("heading", heading),
            ("params", params),
            ("tangential", tangential),
            ("velocity", velocity),
            ("leader", leader),
            ("seq", seq),
            ("received_at", received_at),
            ("enclosing", enclosing),
        ):
            object.__setattr__(t, name, value)
        return t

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
        """One of the ``HOLD_*`` states (brake, wheels straight)."""
        return self in _HOLDING


_HOLDING = frozenset(s for s in UgvState if s.value.startswith("HOLD_"))


class UgvCounters(NamedTuple):
    """Monotonic counters since the core was made (a snapshot per step; immutable, and a named
    tuple because one is made every step: a third of a frozen dataclass's construction time)."""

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
        return self._asdict()


class UgvOutput(NamedTuple):
    """One step's result (immutable; a named tuple, see :class:`UgvCounters`).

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

    Common: ``sysid``, ``role`` (``beta`` | ``convoy``), ``drive``; the GPS gate
    (:class:`~companion.ugv.gps_gate.GpsGate`) rejects a fix farther than ``gps_margin_m`` from
    the truck's position dead-reckoned on its reported velocity (pulled toward accepted fixes
    over ``gps_ref_tau_s``), bridges a rejection by that dead reckoning for
    ``gps_dead_reckon_s`` and takes a new track once it has held for ``gps_confirm_s``.

    Beta: ``leader_sysid``; ``formation`` and ``tangential`` used around the leader's position when
    it broadcasts no formation; ``leader_timeout`` (s) past which the leader (its position and
    its formation) counts as lost; ``peer_timeout`` (s) for avoidance, ``peer_memory_s`` how long
    a peer silent for longer than ``leader_timeout`` (a radio burst) is avoided where it was last
    seen, standing, until it is silent that long (0: not at all); ``avoid_sysids`` (None:
    every fresh peer but the leader); ``track_speed_mps`` / ``track_tau_s``: phi follows the
    leader's ground track (velocity low-passed with time constant ``track_tau_s``) above this
    speed, its heading below half of it; ``feed_forward_gain``; ``extrapolate`` positions by
    velocity times age; ``beyond`` what the truck adds to the paper's field
    (:class:`~companion.formation.params.BeyondPaper`: the band-centring gain, the avoidance
    margins from the reported GPS accuracies, the held and rate-limited heading; the default
    is the paper's pure form).

    Convoy: ``waypoints`` (M, 2) road; ``convoy_speed_mps``; ``convoy_lookahead_m``;
    ``goal_tolerance_m``; ``convoy_lead``; ``members`` (system ids of the other convoy trucks);
    ``clearance_m`` and ``min_semi_axis_m`` of the enclosing ellipse; ``broadcast_tangential``;
    the broadcast formation takes ``kappa``, band widths, ``dr_avoid`` and ``eps`` from
    ``formation``. The ellipse's heading (:meth:`UgvCore._convoy_heading`): ``convoy_heading``
    ``velocity`` (the trucks' mean velocity, the paper's direction of travel) or ``axis`` (from
    the convoy's tail, the last fresh truck of ``members``, to the lead), low-passed over
    ``heading_tau_s`` (0: not) and turning at most ``heading_rate_max`` rad/s (None:
    unlimited). Its semi-axes grow at once and shrink at most ``shrink_rate_max`` m/s (None:
    unlimited).
    """

    sysid: int
    role: str = "beta"
    drive: DriveParams = field(default_factory=DriveParams)
    formation: FormationParams = field(default_factory=FormationParams.table1)
    tangential: str = "rear"
    leader_sysid: int | None = None
    leader_timeout: float = 1.0
    peer_timeout: float = 1.0
    peer_memory_s: float = 0.0
    avoid_sysids: frozenset[int] | None = None
    beyond: BeyondPaper = PAPER
    track_speed_mps: float = 0.3
    track_tau_s: float = 1.0
    feed_forward_gain: float = 1.0
    extrapolate: bool = True
    gps_margin_m: float = 5.0
    gps_ref_tau_s: float = 20.0
    gps_confirm_s: float = 15.0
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
    convoy_heading: str = "velocity"
    heading_tau_s: float = 0.0
    heading_rate_max: float | None = None
    shrink_rate_max: float | None = None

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
            "gps_ref_tau_s",
            "convoy_speed_mps",
            "convoy_lookahead_m",
            "goal_tolerance_m",
            "min_semi_axis_m",
        )
        for name in positive:
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)!r}")
        for name in ("gps_margin_m", "clearance_m", "feed_forward_gain", "gps_dead_reckon_s",
                     "peer_memory_s", "gps_confirm_s"):
            if not getattr(self, name) >= 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if self.convoy_heading not in CONVOY_HEADINGS:
            raise ValueError(f"convoy_heading must be one of {CONVOY_HEADINGS}")
        if not self.heading_tau_s >= 0:
            raise ValueError(f"heading_tau_s must be >= 0, got {self.heading_tau_s!r}")
        for name in ("heading_rate_max", "shrink_rate_max"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise ValueError(f"{name} must be > 0, got {value!r}")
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
            kw["beyond"] = cfg.formation.beyond_paper.to_params()
        if cfg.leader is not None:
            kw["leader_sysid"] = int(cfg.leader.sysid)
            kw["leader_timeout"] = float(cfg.leader.timeout_s)
        kw["peer_timeout"] = float(cfg.failsafe.peer_timeout_s)
        kw["peer_memory_s"] = float(cfg.failsafe.peer_memory_s)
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
                convoy_heading=str(c.heading),
                heading_tau_s=float(c.heading_tau_s),
                heading_rate_max=None if c.heading_rate_max_deg_s is None
                else math.radians(float(c.heading_rate_max_deg_s)),
                shrink_rate_max=None if c.shrink_rate_max_mps is None
                else float(c.shrink_rate_max_mps),
            )
        return cls(**kw)


class UgvCore:
    """One truck's companion core; see the module docstring for the behaviour.

    The step works on plain floats (positions and velocities as ``(x, y)`` tuples, the field of
    :func:`~companion.formation.field.field_at`, :func:`~companion.ugv.drive.drive_one`) and
    remembers what does not change between steps: the target made from a received broadcast
    (until another message object arrives) and the field constants of its params.
    """

    def __init__(self, params: UgvCoreParams) -> None:
        self.params = params
        self._gate = GpsGate(params.gps_margin_m, params.gps_ref_tau_s, params.gps_confirm_s)
        self._settled = False
        self._state = UgvState.CONVOY if params.role == "convoy" else UgvState.FORMATION
        self._last_now: float | None = None
        self._track_vel: tuple[float, float] | None = None
        self._track_on = False
        self._road = Polyline(np.array(params.waypoints)) if params.role == "convoy" else None
        # The road speed is set by the role, not by a field: no dead band on the road.
        self._road_drive = dataclasses.replace(params.drive, dead_band=0.0, dead_band_exit=0.0)
        self._s = 0.0
        self._s_started = False
        self._done = False
        self._seq = 0
        self._counts: dict[str, int] = UgvCounters().as_dict()
        self._used_pos: tuple[float, float] | None = None
        # the last received broadcast and its target, the last target's floats, field constants
        self._msg: Any = None
        self._msg_target: FormationTarget | None = None
        self._xy_of: FormationTarget | None = None
        self._target_xy = (0.0, 0.0, 0.0, 0.0)
        self._k_of: FormationParams | None = None
        self._k: FieldConstants | None = None
        # beta: the heading held and rate-limited (beyond the paper) and the last broadcast
        bp = params.beyond
        self._heading = (
            None if bp.heading_rate is None else HeadingHold(bp.heading_rate, bp.heading_hold_s)
        )
        self._last_formation: FormationTarget | None = None
        # beta: the ring's turn rate for the turn feed-forward (beyond the paper)
        self._turn = (
            TurnRate(TURN_RATE_TAU_S, bp.heading_rate or MAX_TURN_RATE)
            if bp.turn_feed_forward else None
        )
        # avoided peers: sysid -> (x, y, h_acc, when last fresh); kept peer_memory_s after
        self._ghosts: dict[int, tuple[float, float, float, float]] = {}
        # the convoy lead's last ring (semi-axes and params), its heading and when it was set
        self._ring_axes = (math.nan, math.nan)
        self._ring: FormationParams | None = None
        self._lead_heading: float | None = None
        self._lead_heading_at = 0.0
        self._ring_at = 0.0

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

    def _output(
        self,
        cmd: DriveCommand,
        state: UgvState,
        vec: tuple[float, float] | None = None,
        broadcast: FormationTarget | None = None,
        used: FormationTarget | None = None,
    ) -> UgvOutput:
        counts = self._counts
        if state in _HOLDING:
            counts["hold_steps"] += 1
            if state != self._state:
                if state == UgvState.HOLD_LEADER_LOST:
                    counts["leader_lost"] += 1
                elif state == UgvState.HOLD_NO_POSITION:
                    counts["no_position"] += 1
        self._state = state
        field_vec = np.zeros(2) if vec is None else np.array(vec)
        counts["gps_rejected"] = self._gate.rejected
        counts["gps_reacquired"] = self._gate.reacquired
        pos = None if self._used_pos is None else np.array(self._used_pos)
        return UgvOutput(cmd, state, field_vec, broadcast, UgvCounters(**counts), used, pos)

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
        ``FormationBroadcast`` (converted by :meth:`FormationTarget.from_broadcast`, once per
        message object: the bus makes a new one for every message it receives) or None.
        """
        if type(peers) is not dict and not isinstance(peers, Mapping):
            peers = {q.sysid: q for q in peers}
        if formation is not None and not isinstance(formation, FormationTarget):
            if formation is not self._msg:
                self._msg_target = FormationTarget.from_broadcast(formation)
                self._msg = formation
            formation = self._msg_target
        dt = 0.0 if self._last_now is None else max(now - self._last_now, 0.0)
        self._last_now = now
        self._counts["steps"] += 1
        self._used_pos = None
        pos = _xy(own.position) if own.valid else None
        if (
            pos is None
            or not (math.isfinite(pos[0]) and math.isfinite(pos[1]))
            or not math.isfinite(own.heading)
        ):
            self._settled = False
            return self._output(DriveCommand.stop(), UgvState.HOLD_NO_POSITION)
        if not self._gate.check(now, pos, _xy(own.velocity), own.time):
            carried = self._gate.dead_reckoned(now, self.params.gps_dead_reckon_s)
            if carried is None:
                self._settled = False
                return self._output(DriveCommand.stop(), UgvState.HOLD_GPS_JUMP)
            self._counts["gps_dead_reckoned"] += 1
            pos = carried
        self._used_pos = pos
        if self.params.role == "convoy":
            return self._convoy(now, pos, own, peers)
        return self._beta(now, dt, pos, own, peers, formation)

    def _peer_xyv(self, age: float, peer: PeerState) -> tuple[float, float, float, float]:
        """A peer's position and velocity ``(x, y, vx, vy)``; the position carried forward by
        the velocity over its ``age`` (clamped to ``[0, peer_timeout]``) when extrapolating."""
        x, y = _xy(peer.position)
        vx, vy = _xy(peer.velocity)
        if self.params.extrapolate:
            age = min(max(age, 0.0), self.params.peer_timeout)
            x, y = x + vx * age, y + vy * age
        return x, y, vx, vy

    def _leader_phi(self, dt: float, leader: PeerState) -> float:
        """phi from the leader's ground track when it moves, else its heading ("Frames")."""
        vx, vy = _xy(leader.velocity)
        if self._track_vel is None:
            tx, ty = vx, vy
        else:
            a = 1.0 - math.exp(-dt / self.params.track_tau_s)
            tx, ty = self._track_vel
            tx, ty = tx + a * (vx - tx), ty + a * (vy - ty)
        self._track_vel = (tx, ty)
        thr = self.params.track_speed_mps
        self._track_on = math.hypot(tx, ty) > (0.5 * thr if self._track_on else thr)
        if self._track_on:
            return math.atan2(ty, tx)
        return wrap_one(float(leader.heading))

    def _floats_of(self, target: FormationTarget) -> tuple[float, float, float, float]:
        """``(cx, cy, vx, vy)`` of a target's centre and velocity, remembered for the last one."""
        if target is not self._xy_of:
            self._target_xy = (*_xy(target.center), *_xy(target.velocity))
            self._xy_of = target
        return self._target_xy

    def _constants(self, params: FormationParams) -> FieldConstants:
        """The field constants of ``params`` (eqs 7-16), remembered for the last params."""
        if params is not self._k_of or self._k is None:
            self._k = field_constants(params)
            self._k_of = params
        return self._k

    def remembered_peers(self, now: float) -> list[tuple[int, float, float, float, float]]:
        """The neighbours this truck avoids or would avoid if they fell silent: ``(sysid, x, y,
        h_acc, age)`` with ``age`` the seconds since each was last fresh at ``now`` (what
        :meth:`restore_peers` takes back, e.g. after a daemon restart)."""
        return [(sid, gx, gy, acc, max(0.0, now - seen))
                for sid, (gx, gy, acc, seen) in self._ghosts.items()]

    def restore_peers(self, now: float,
                      rows: Iterable[tuple[int, float, float, float, float]]) -> None:
        """Remember ``rows`` (as :meth:`remembered_peers` gives them) as last seen ``age``
        before ``now``; a neighbour heard since keeps what was heard."""
        for sid, gx, gy, acc, age in rows:
            if sid != self.params.sysid and sid not in self._ghosts:
                self._ghosts[sid] = (gx, gy, acc, now - age)

    def _beta(
        self,
        now: float,
        dt: float,
        pos: tuple[float, float],
        own: VehicleState,
        peers: Mapping[int, PeerState],
        formation: FormationTarget | None,
    ) -> UgvOutput:
        p = self.params
        lid = p.leader_sysid
        leader = peers.get(lid) if lid is not None else None
        leader_fresh = leader is not None and leader.age(now) <= p.leader_timeout
        if formation is not None and formation.leader != lid:
            self._counts["formations_ignored"] += 1
            formation = None
        form_fresh = formation is not None and formation.age(now) <= p.leader_timeout
        phi_track = self._leader_phi(dt, leader) if leader_fresh and leader is not None else 0.0
        hold = self._heading
        if hold is not None and (form_fresh or leader_fresh):
            phi = hold.update(
                now, formation.heading if form_fresh and formation is not None else None,
                phi_track if leader_fresh else None,
            )
        else:
            phi = None
        if form_fresh and formation is not None:
            self._counts["formations_used"] += 1
            self._last_formation = formation
            cx, cy, vx, vy = self._floats_of(formation)
            target = formation
            heading = formation.heading if phi is None else phi
            if p.extrapolate:
                age = min(max(formation.age(now), 0.0), p.leader_timeout)
                cx, cy = cx + vx * age, cy + vy * age
            if p.extrapolate or heading != formation.heading:
                target = FormationTarget._trusted(
                    np.array((cx, cy)), heading, formation.params,
                    formation.tangential, formation.velocity, formation.leader, formation.seq,
                    formation.received_at, formation.enclosing,
                )
        elif leader_fresh and leader is not None:
            cx, cy, vx, vy = self._peer_xyv(leader.age(now), leader)
            # Held (beyond the paper): the last broadcast ring and mode around the leader, at
            # the held heading; the paper-era fallback: the configured ring at the track or yaw.
            last = self._last_formation if hold is not None else None
            ring, mode = (p.formation, p.tangential) if last is None else (last.params,
                                                                          last.tangential)
            target = FormationTarget._trusted(
                np.array((cx, cy)), float(phi_track if phi is None else phi), ring, mode,
                np.array((vx, vy)), leader.sysid, 0, leader.received_at, False,
            )
        else:
            self._track_vel = None
            self._track_on = False
            self._settled = False
            if self._turn is not None:
                self._turn.reset()
            return self._output(DriveCommand.stop(), UgvState.HOLD_LEADER_LOST)

        avoid = p.avoid_sysids
        bp = p.beyond
        widen = bp.accuracy_sigmas > 0
        others = []
        margins: list[float] | None = [] if widen else None
        ghosts = self._ghosts
        for sid, q in peers.items():
            if sid == p.sysid or sid == lid or (avoid is not None and sid not in avoid):
                continue
            age = q.age(now)
            if age <= p.peer_timeout:
                gx, gy = self._peer_xyv(age, q)[:2]
                ghosts[sid] = (gx, gy, q.h_acc, now)
        # fresh peers where they are now; a peer silent for longer than a radio burst (the
        # leader timeout) is taken as stopped where last seen, for peer_memory_s
        burst = max(p.leader_timeout, p.peer_timeout)
        for sid, (gx, gy, acc, seen) in list(ghosts.items()):
            silent = now - seen
            if silent > p.peer_memory_s:
                del ghosts[sid]
                continue
            if 0.0 < silent <= burst:
                continue
            others.append((gx, gy))
            if margins is not None:
                margins.append(pair_margin(own.h_acc, acc, bp.accuracy_sigmas,
                                           bp.accuracy_correlation))
        k = self._constants(target.params)
        # the spring keeps off the band's edges by the uncertainty of own vs leader position
        edge = 0.0
        if widen and bp.centering:
            lead_acc = leader.h_acc if leader is not None else math.nan
            edge = pair_margin(own.h_acc, lead_acc, bp.accuracy_sigmas, bp.accuracy_correlation)
        fx, fy = field_at(pos[0], pos[1], cx, cy, target.heading, others, k, target.tangential,
                          bp.centering, margins, edge)
        if bp.approach_gain:
            stretch = float(approach_stretch(pos, (cx, cy), target.heading, target.params,
                                             bp.approach_gain))
            fx, fy = fx * stretch, fy * stretch
        gain = p.feed_forward_gain
        ffx, ffy = gain * vx, gain * vy
        if self._turn is not None:
            # the velocity of the truck's place on the ring turning at omega about its centre
            omega = self._turn.update(now, float(target.heading))
            ffx -= omega * (pos[1] - cy)
            ffy += omega * (pos[0] - cx)
        ovx, ovy = _xy(own.velocity)
        cmd = drive_one(
            fx, fy, float(own.heading), ffx, ffy, self._settled, None, p.drive,
            math.hypot(ovx, ovy),
        )
        self._settled = cmd.settled
        state = UgvState.SETTLED if self._settled else UgvState.FORMATION
        return self._output(cmd, state, (fx, fy), used=target)

    def _convoy(
        self,
        now: float,
        pos: tuple[float, float],
        own: VehicleState,
        peers: Mapping[int, PeerState],
    ) -> UgvOutput:
        p = self.params
        road = self._road
        assert road is not None
        x, y = pos
        window = math.inf if not self._s_started else 4.0 * p.convoy_lookahead_m
        self._s = road.project(pos, self._s, window)
        self._s_started = True
        ex, ey = road.end
        remaining = min(road.length - self._s, math.hypot(ex - x, ey - y))
        if remaining <= p.goal_tolerance_m:
            self._done = True
        if self._done:
            cmd = DriveCommand.stop()
            state = UgvState.CONVOY_DONE
        else:
            ax, ay = road.xy_at(self._s + p.convoy_lookahead_m)
            tx, ty = ax - x, ay - y
            dist = math.hypot(tx, ty)
            if dist < 1e-6:
                tx, ty, dist = math.cos(own.heading), math.sin(own.heading), 1.0
            ramp = min(max(remaining / (2.0 * p.convoy_lookahead_m), 0.25), 1.0)
            speed = p.convoy_speed_mps
            vx = tx / dist * speed * ramp
            vy = ty / dist * speed * ramp
            cmd = drive_one(0.0, 0.0, float(own.heading), vx, vy, False, dist, self._road_drive)
            state = UgvState.CONVOY
        broadcast = self._convoy_formation(now, pos, own, peers) if p.convoy_lead else None
        return self._output(cmd, state, None, broadcast)

    def _convoy_formation(
        self,
        now: float,
        pos: tuple[float, float],
        own: VehicleState,
        peers: Mapping[int, PeerState],
    ) -> FormationTarget:
        """Ellipse enclosing the lead and its fresh members -> the formation to broadcast.

        Heading: :meth:`_convoy_heading`. Semi-axes ``a`` (along the heading) and ``b`` give
        ``R* = a``, ``gamma = a/b`` (eq 5): the smallest ellipse of that heading holding every
        truck's clearance disc, so a heading that lags the convoy's turn widens the ring instead
        of letting a truck out of it. With ``shrink_rate_max`` a semi-axis shrinks no faster
        than that (a larger ellipse of the same centre and heading still holds every disc):
        as the tail leaves the hairpin the ring's rear retracts at ~1.7 m/s on top of the
        convoy's 2 m/s and its turn, and the UAVs there, at their speed limit, fell 5-9 m
        outside the band.
        """
        p = self.params
        pts = [pos]
        ox, oy = _xy(own.velocity)
        sx, sy, n = 0.0 + ox, 0.0 + oy, 1
        for sid in p.members:
            q = peers.get(sid)
            if sid != p.sysid and q is not None:
                age = q.age(now)
                if age <= p.peer_timeout:
                    qx, qy, qvx, qvy = self._peer_xyv(age, q)
                    pts.append((qx, qy))
                    sx, sy, n = sx + qvx, sy + qvy, n + 1
        vx, vy = sx / n, sy / n
        heading = self._convoy_heading(now, pts, vx, vy)
        ell = enclosing_ellipse(pts, heading, p.clearance_m, p.min_semi_axis_m)
        if p.shrink_rate_max is not None and self._ring is not None:
            shrink = p.shrink_rate_max * max(0.0, now - self._ring_at)
            pa, pb = self._ring_axes
            if ell.a < pa - shrink or ell.b < pb - shrink:
                ell = dataclasses.replace(ell, a=max(ell.a, pa - shrink), b=max(ell.b, pb - shrink))
        self._ring_at = now
        if (ell.a, ell.b) != self._ring_axes or self._ring is None:
            # a convoy inside the minimal circle gives the same ring step after step
            self._ring_axes, self._ring = (ell.a, ell.b), ell.params(p.formation)
        self._seq = (self._seq + 1) % 65536
        self._counts["formations_broadcast"] += 1
        return FormationTarget._trusted(
            ell.center, ell.heading, self._ring, p.broadcast_tangential,
            np.array((vx, vy)), p.sysid, self._seq, now, True,
        )

    def _convoy_heading(
        self, now: float, pts: list[tuple[float, float]], vx: float, vy: float
    ) -> float:
        """The enclosing ellipse's heading phi (rad CCW from east) at ``now``.

        Raw: ``velocity``: the convoy's mean velocity ``(vx, vy)`` when faster than
        ``track_speed_mps``; ``axis``: from the tail (the last fresh truck of ``members``,
        ``pts[-1]``, the order the convoy drives in) to the lead (``pts[0]``), when it is more
        than ``min_semi_axis_m`` away. Otherwise the last heading,
        or the road's direction at the lead before there is one. A mean of noisy Doppler
        velocities jitters by a few degrees on a straight and swings by up to ~170 degrees in
        a second while the trucks fold around a hairpin; the axis turns with the convoy's
        geometry. Then ``heading_tau_s`` low-passes it and ``heading_rate_max`` limits its turn
        rate: the ring's tips, 40-50 m out, move ``a`` times the turn rate, and its followers
        fly at a few m/s (docs/equations.md, "Beyond the paper").
        """
        p = self.params
        last = self._lead_heading
        raw: float | None = None
        if p.convoy_heading == "axis":
            (lx, ly), (tx, ty) = pts[0], pts[-1]
            if math.hypot(lx - tx, ly - ty) > p.min_semi_axis_m:
                raw = math.atan2(ly - ty, lx - tx)
        elif math.hypot(vx, vy) > p.track_speed_mps:
            raw = math.atan2(vy, vx)
        if raw is None:
            if last is not None:
                return last
            assert self._road is not None
            raw = self._road.heading_at(self._s)
        if last is None:
            heading = raw
        else:
            dt = max(0.0, now - self._lead_heading_at)
            turn = wrap_one(raw - last)
            if p.heading_tau_s > 0:
                turn *= 1.0 - math.exp(-dt / p.heading_tau_s)
            if p.heading_rate_max is not None:
                limit = p.heading_rate_max * dt
                turn = min(limit, max(-limit, turn))
            heading = wrap_one(last + turn)
        self._lead_heading, self._lead_heading_at = heading, now
        return heading
