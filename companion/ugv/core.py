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
from collections.abc import Iterable, Mapping
from typing import Any

import numpy as np

from companion.angles import wrap_pi
from companion.formation import (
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
from companion.ugv.core_types import (
    CONVOY_HEADINGS,
    HOLDING_STATES,
    MAX_TURN_RATE,
    TURN_RATE_TAU_S,
    FormationTarget,
    UgvCoreParams,
    UgvCounters,
    UgvOutput,
    UgvState,
    plain_xy,
)
from companion.ugv.drive import DriveCommand, drive_one, travel_limit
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


def _stretch(pos: tuple[float, float], cx: float, cy: float, heading: float,
             params: FormationParams, outer: float, gain: float) -> float:
    """``approach_stretch`` of one point, exactly: 1.0 when eq 5's ``r`` is clearly inside the
    band's outer edge ``outer`` (``R* + dR_out``), where the factor is ``1 + g * 0``; otherwise
    (near or beyond the edge, or not finite) the array function itself. ``r`` is taken in plain
    floats as eq 3 and 5 (the same ``cos``/``sin`` products as the array path); ``math.hypot``
    may differ from numpy's in the last bit, so the margin of 1e-9 relative decides only where
    neither can reach the edge (the array call cost ~10 us a step, a fifth of the step)."""
    phi = float(heading)
    cos, sin = math.cos(phi), math.sin(phi)
    dx, dy = pos[0] - cx, pos[1] - cy
    r = math.hypot(cos * dx + sin * dy, params.gamma * (-sin * dx + cos * dy))
    if r < outer * (1.0 - 1e-9) and math.isfinite(gain):
        return 1.0
    return float(approach_stretch(pos, (cx, cy), heading, params, gain))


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
        # avoided peers: sysid -> (x, y, vx, vy, h_acc, when last fresh); kept peer_memory_s after
        self._ghosts: dict[int, tuple[float, float, float, float, float, float]] = {}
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

    def _output(
        self,
        cmd: DriveCommand,
        state: UgvState,
        vec: tuple[float, float] | None = None,
        broadcast: FormationTarget | None = None,
        used: FormationTarget | None = None,
    ) -> UgvOutput:
        counts = self._counts
        if state in HOLDING_STATES:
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
                self._msg_target = FormationTarget.from_broadcast(formation, self._msg_target)
                self._msg = formation
            formation = self._msg_target
        dt = 0.0 if self._last_now is None else max(now - self._last_now, 0.0)
        self._last_now = now
        self._counts["steps"] += 1
        self._used_pos = None
        pos = plain_xy(own.position) if own.valid else None
        if (
            pos is None
            or not (math.isfinite(pos[0]) and math.isfinite(pos[1]))
            or not math.isfinite(own.heading)
        ):
            self._settled = False
            return self._output(DriveCommand.stop(), UgvState.HOLD_NO_POSITION)
        if not self._gate.check(now, pos, plain_xy(own.velocity), own.time):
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
        x, y = plain_xy(peer.position)
        vx, vy = plain_xy(peer.velocity)
        if self.params.extrapolate:
            age = min(max(age, 0.0), self.params.peer_timeout)
            x, y = x + vx * age, y + vy * age
        return x, y, vx, vy

    def _leader_phi(self, dt: float, leader: PeerState) -> float:
        """phi from the leader's ground track when it moves, else its heading ("Frames")."""
        vx, vy = plain_xy(leader.velocity)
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
        return wrap_pi(float(leader.heading))

    def _floats_of(self, target: FormationTarget) -> tuple[float, float, float, float]:
        """``(cx, cy, vx, vy)`` of a target's centre and velocity, remembered for the last one."""
        if target is not self._xy_of:
            self._target_xy = (*plain_xy(target.center), *plain_xy(target.velocity))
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
                for sid, (gx, gy, _, _, acc, seen) in self._ghosts.items()]

    def restore_peers(self, now: float,
                      rows: Iterable[tuple[int, float, float, float, float]]) -> None:
        """Remember ``rows`` (as :meth:`remembered_peers` gives them) as last seen ``age``
        before ``now``; a neighbour heard since keeps what was heard."""
        for sid, gx, gy, acc, age in rows:
            if sid != self.params.sysid and sid not in self._ghosts:
                self._ghosts[sid] = (gx, gy, 0.0, 0.0, acc, now - age)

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
                ghosts[sid] = (*self._peer_xyv(age, q), q.h_acc, now)
        # fresh peers where they are now; a peer silent for longer than a radio burst (the
        # leader timeout) is taken as stopped where last seen, for peer_memory_s; one silent
        # for less is not avoided (it may be moving on unheard) but not closed on (travel_limit)
        burst = max(p.leader_timeout, p.peer_timeout)
        # (x, y, margin, vx, vy): every peer standing where last seen, those silent within the
        # burst carried on at their last velocity
        remembered: list[tuple[float, float, float, float, float]] = []
        unheard: list[tuple[float, float, float, float, float]] = []
        for sid, (gx, gy, gvx, gvy, acc, seen) in list(ghosts.items()):
            silent = now - seen
            if silent > p.peer_memory_s:
                del ghosts[sid]
                continue
            margin = (pair_margin(own.h_acc, acc, bp.accuracy_sigmas, bp.accuracy_correlation)
                      if widen else 0.0)
            remembered.append((gx, gy, margin, 0.0, 0.0))
            if 0.0 < silent <= burst:
                # carried on at its last velocity: a radio burst, it drives on with the ring
                unheard.append((gx + gvx * silent, gy + gvy * silent, margin, gvx, gvy))
                continue
            others.append((gx, gy))
            if margins is not None:
                margins.append(margin)
        k = self._constants(target.params)
        # the spring keeps off the band's edges by the uncertainty of own vs leader position
        edge = 0.0
        if widen and bp.centering:
            lead_acc = leader.h_acc if leader is not None else math.nan
            edge = pair_margin(own.h_acc, lead_acc, bp.accuracy_sigmas, bp.accuracy_correlation)
        fx, fy = field_at(pos[0], pos[1], cx, cy, target.heading, others, k, target.tangential,
                          bp.centering, margins, edge, bp.tangential_yield)
        if bp.approach_gain:
            stretch = _stretch(pos, cx, cy, target.heading, target.params, k.outer,
                               bp.approach_gain)
            fx, fy = fx * stretch, fy * stretch
        gain = p.feed_forward_gain
        ffx, ffy = gain * vx, gain * vy
        if self._turn is not None:
            # the velocity of the truck's place on the ring turning at omega about its centre
            omega = self._turn.update(now, float(target.heading))
            ffx -= omega * (pos[1] - cy)
            ffy += omega * (pos[0] - cx)
        ovx, ovy = plain_xy(own.velocity)
        cmd = drive_one(
            fx, fy, float(own.heading), ffx, ffy, self._settled, None, p.drive,
            math.hypot(ovx, ovy),
        )
        # never backed toward a remembered peer (standing), never closing on one unheard faster
        # than it was last heard moving away (travel_limit)
        backing = cmd.speed_mps < 0.0
        near = remembered if backing else unheard
        if cmd.speed_mps != 0.0 and near:
            room = target.params.dr_avoid + p.drive.stop_clearance_m
            limit = travel_limit(pos[0], pos[1], float(own.heading), backing,
                                 [(x, y) for x, y, *_ in near], [room + q[2] for q in near],
                                 [(vx, vy) for *_, vx, vy in near])
            if abs(cmd.speed_mps) > limit:
                speed = math.copysign(limit, cmd.speed_mps)
                cmd = DriveCommand(cmd.steering_rad if limit > 0.0 else 0.0, speed,
                                   cmd.settled)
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
        ox, oy = plain_xy(own.velocity)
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
            turn = wrap_pi(raw - last)
            if p.heading_tau_s > 0:
                turn *= 1.0 - math.exp(-dt / p.heading_tau_s)
            if p.heading_rate_max is not None:
                limit = p.heading_rate_max * dt
                turn = min(limit, max(-limit, turn))
            heading = wrap_pi(last + turn)
        self._lead_heading, self._lead_heading_at = heading, now
        return heading
