"""What the UGV core takes and gives (companion.ugv.core): the formation target a truck drives
around, its parameters, its state and its step's output. Positions are world ENU metres,
headings radians counter-clockwise from east (docs/equations.md, "Frames and units")."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import StrEnum
from typing import Any, NamedTuple

import numpy as np

from companion.formation import (
    PAPER,
    TANGENTIAL_MODES,
    BeyondPaper,
    FormationParams,
)
from companion.ugv.drive import DriveCommand, DriveParams

_F64 = np.dtype(np.float64)
#: where the convoy lead's ellipse heading comes from (UgvCoreParams.convoy_heading)
CONVOY_HEADINGS = ("velocity", "axis")
#: time constant of the ring's turn-rate estimate (s): a few of the leader's 5 Hz broadcasts
TURN_RATE_TAU_S = 0.5
#: the turn rate the feed-forward takes at most without a heading rate limit (rad/s, 20 deg/s)
MAX_TURN_RATE = math.radians(20.0)


def plain_xy(v: object) -> tuple[float, float]:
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
    return np.array(plain_xy(v))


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
    def from_broadcast(cls, msg: Any, previous: FormationTarget | None = None) -> FormationTarget:
        """From a received ``companion.link.fieldbus.FormationBroadcast`` (duck-typed): its
        ``center heading r_star gamma kappa dr_in dr_out dr_avoid eps tangential velocity
        leader_sysid seq received_at enclosing``; a ``velocity`` of None becomes zeros. The
        ``previous`` target's params are kept when the message carries the same
        (:meth:`FormationParams.of`)."""
        params = FormationParams.of(msg, None if previous is None else previous.params)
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
        return self in HOLDING_STATES


HOLDING_STATES = frozenset(s for s in UgvState if s.value.startswith("HOLD_"))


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
