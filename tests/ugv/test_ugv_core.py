"""UgvCore: beta field steering, phi, feed-forward, failsafes, GPS gate, convoy role."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest
from ugv_helpers import Bicycle, own_state, peer

from companion.formation import FormationParams, field_vector, weighted_radius
from companion.state import VehicleState
from companion.ugv.core import (
    FormationTarget,
    UgvCore,
    UgvCoreParams,
    UgvOutput,
    UgvState,
)
from companion.ugv.drive import DriveParams

LEADER = 1
ME = 11
T1 = FormationParams.table1()


def beta(**kw) -> UgvCore:
    return UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, **kw))


def run_static(core: UgvCore, own: VehicleState, peers: dict, steps: int = 1, dt: float = 0.1):
    out: UgvOutput | None = None
    for k in range(steps):
        t = own.time + k * dt
        fresh = {
            sid: peer(sid, *q.position[:2], t, q.velocity[:2], q.heading)
            for sid, q in peers.items()
        }
        out = core.step(t, own_state(*own.position[:2], own.heading, t), fresh, None)
    assert out is not None
    return out


def test_beta_inside_band_steers_outward_and_outside_steers_inward():
    leader = {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}
    # heading north at (2, 0): outward is east, a right turn (+steering)
    inside = run_static(beta(), own_state(2.0, 0.0, math.pi / 2), leader)
    assert inside.state == UgvState.FORMATION
    assert inside.field_vector[0] > 0.5
    assert inside.command.steering_rad > 0 and inside.command.speed_mps > 0
    # heading north at (30, 0): inward is west, a left turn (-steering)
    outside = run_static(beta(), own_state(30.0, 0.0, math.pi / 2), leader)
    assert outside.field_vector[0] < -0.5
    assert outside.command.steering_rad < 0 and outside.command.speed_mps > 0


def test_beta_field_matches_formation_library_with_avoidance_of_ground_peers():
    peers = {
        LEADER: peer(LEADER, 0.0, 0.0, 0.0),
        12: peer(12, -6.0, 3.0, 0.0),
        13: peer(13, -8.0, -3.0, 0.0),
    }
    out = beta().step(0.0, own_state(-7.0, 0.5, 0.0), peers, None)
    expected = field_vector(
        np.array([-7.0, 0.5]), np.zeros(2), 0.0, T1, np.array([[-6.0, 3.0], [-8.0, -3.0]])
    )
    assert out.field_vector == pytest.approx(expected)
    only12 = beta(avoid_sysids=frozenset({12})).step(0.0, own_state(-7.0, 0.5, 0.0), peers, None)
    expected12 = field_vector(np.array([-7.0, 0.5]), np.zeros(2), 0.0, T1, np.array([[-6.0, 3.0]]))
    assert only12.field_vector == pytest.approx(expected12)


def test_stale_peers_are_not_avoided():
    peers = {LEADER: peer(LEADER, 0.0, 0.0, 10.0), 12: peer(12, -6.0, 1.0, 8.0)}
    out = beta().step(10.0, own_state(-7.0, 0.0, 0.0, 10.0), peers, None)
    expected = field_vector(np.array([-7.0, 0.0]), np.zeros(2), 0.0, T1, None)
    assert out.field_vector == pytest.approx(expected)


def test_phi_follows_leader_ground_track_when_moving_else_its_heading():
    core = beta()
    t = 0.0
    for _ in range(60):  # leader flies east with its nose north
        leader = peer(LEADER, t * 2.0, 0.0, t, v=(2.0, 0.0), heading=math.pi / 2)
        out = core.step(t, own_state(t * 2.0, -12.0, 0.0, t, v=(2.0, 0.0)), {LEADER: leader},
                        None)
        t += 0.1
    assert out.formation is not None
    assert out.formation.heading == pytest.approx(0.0, abs=1e-9)
    hover = beta()
    leader = peer(LEADER, 0.0, 0.0, 0.0, heading=0.7)
    out = hover.step(0.0, own_state(0.0, -12.0, 0.0), {LEADER: leader}, None)
    assert out.formation.heading == pytest.approx(0.7)


def test_phi_track_is_smoothed():
    core = beta(track_tau_s=1.0)
    leader = peer(LEADER, 0.0, 0.0, 0.0, v=(1.0, 0.0))
    core.step(0.0, own_state(0.0, -12.0, 0.0), {LEADER: leader}, None)
    turned = peer(LEADER, 0.0, 0.0, 0.1, v=(0.0, 1.0))
    out = core.step(0.1, own_state(0.0, -12.0, 0.0, 0.1), {LEADER: turned}, None)
    assert 0.0 < out.formation.heading < 0.2  # one 0.1 s step of a 1 s low-pass


def test_feed_forward_keeps_follower_moving_with_leader():
    # At the rear of the ring (x_r = -R*, y_r = 0) the field is ~0.
    still = beta().step(0.0, own_state(-7.0, 0.0, 0.0), {LEADER: peer(LEADER, 0, 0, 0)}, None)
    assert np.hypot(*still.field_vector) < 0.01
    assert still.command.speed_mps == 0.0 and still.state == UgvState.SETTLED
    moving = beta().step(
        0.0, own_state(-7.0, 0.0, 0.0), {LEADER: peer(LEADER, 0, 0, 0, v=(1.0, 0.0))}, None
    )
    assert moving.command.speed_mps == pytest.approx(1.0, abs=0.02)
    assert moving.formation.velocity == pytest.approx([1.0, 0.0])
    no_ff = beta(feed_forward_gain=0.0).step(
        0.0, own_state(-7.0, 0.0, 0.0), {LEADER: peer(LEADER, 0, 0, 0, v=(1.0, 0.0))}, None
    )
    assert no_ff.command.speed_mps == 0.0


def test_broadcast_formation_is_used_and_extrapolated():
    p = FormationParams.from_axes(10.0, 5.0)
    target = FormationTarget(
        center=[5.0, 5.0],
        heading=0.3,
        params=p,
        tangential="cw",
        velocity=[1.0, 0.0],
        leader=LEADER,
        seq=4,
        received_at=0.0,
    )
    out = beta().step(0.5, own_state(0.0, 0.0, 0.0, 0.5), {}, target)
    assert out.state in (UgvState.FORMATION, UgvState.SETTLED)
    assert out.formation.center == pytest.approx([5.5, 5.0])
    expected = field_vector(np.zeros(2), np.array([5.5, 5.0]), 0.3, p, None, tangential="cw")
    assert out.field_vector == pytest.approx(expected)
    other = FormationTarget(center=[5.0, 5.0], heading=0.3, params=p, leader=99, received_at=0.5)
    ignored = beta().step(0.5, own_state(0.0, 0.0, 0.0, 0.5), {}, other)
    assert ignored.state == UgvState.HOLD_LEADER_LOST
    assert ignored.counters.formations_ignored == 1


def _broadcast(**changes):
    """A received FORMATION as the field bus gives it (duck-typed FormationBroadcast)."""
    fields = dict(
        center=np.array([5.0, 5.0]), heading=0.3, r_star=10.0, gamma=2.0, kappa=1.0, dr_in=3.0,
        dr_out=4.0, dr_avoid=5.0, eps=1e-4, tangential="cw", velocity=np.array([1.0, 0.0]),
        leader_sysid=LEADER, seq=1, received_at=0.0, enclosing=False,
    )
    fields.update(changes)
    return SimpleNamespace(**fields)


def test_received_broadcast_is_converted_once_per_message_and_extrapolated_every_step():
    core = beta()
    msg = _broadcast()
    p = FormationParams.from_axes(10.0, 5.0)
    outs = [core.step(t, own_state(0.0, 0.0, 0.0, t), {}, msg) for t in (0.1, 0.2, 0.3)]
    assert outs[0].formation.params is outs[2].formation.params
    for t, out in zip((0.1, 0.2, 0.3), outs, strict=True):
        assert out.formation.center == pytest.approx([5.0 + t, 5.0])
        expected = field_vector(np.zeros(2), np.array([5.0 + t, 5.0]), 0.3, p, None, None, "cw")
        assert out.field_vector == pytest.approx(expected, abs=1e-15)
    assert msg.center.tolist() == [5.0, 5.0]
    moved = _broadcast(center=np.array([8.0, 5.0]), r_star=12.0, seq=2, received_at=0.3,
                       velocity=None, tangential="rear")
    out = core.step(0.4, own_state(0.0, 0.0, 0.0, 0.4), {}, moved)
    assert out.formation.center == pytest.approx([8.0, 5.0]) and out.formation.seq == 2
    assert out.formation.params == FormationParams.from_axes(12.0, 6.0)
    expected = field_vector(np.zeros(2), np.array([8.0, 5.0]), 0.3, out.formation.params, None)
    assert out.field_vector == pytest.approx(expected, abs=1e-15)
    assert out.counters.formations_used == 4


def test_leader_stale_stops_within_one_step_and_resumes():
    core = beta()
    pos = own_state(20.0, 0.0, math.pi, 0.0)
    out = core.step(0.0, pos, {LEADER: peer(LEADER, 0, 0, 0.0)}, None)
    assert out.command.speed_mps > 0
    stale = {LEADER: peer(LEADER, 0, 0, 0.0)}
    out = core.step(1.2, own_state(20.0, 0.0, math.pi, 1.2), stale, None)
    assert out.state == UgvState.HOLD_LEADER_LOST
    assert out.command.speed_mps == 0.0 and out.command.steering_rad == 0.0
    out = core.step(1.3, own_state(20.0, 0.0, math.pi, 1.3), stale, None)
    assert out.state == UgvState.HOLD_LEADER_LOST and out.counters.leader_lost == 1
    out = core.step(
        1.4, own_state(20.0, 0.0, math.pi, 1.4), {LEADER: peer(LEADER, 0, 0, 1.4)}, None
    )
    assert out.state == UgvState.FORMATION and out.command.speed_mps > 0


def test_invalid_own_position_stops():
    core = beta()
    leader = {LEADER: peer(LEADER, 0, 0, 0.0)}
    assert core.step(0.0, own_state(20.0, 0.0, math.pi), leader, None).command.speed_mps > 0
    bad = own_state(20.0, 0.0, math.pi, 0.1)
    bad.valid = False
    out = core.step(0.1, bad, leader, None)
    assert out.state == UgvState.HOLD_NO_POSITION and out.command.speed_mps == 0.0
    nan = own_state(float("nan"), 0.0, math.pi, 0.2)
    assert core.step(0.2, nan, leader, None).state == UgvState.HOLD_NO_POSITION
    out = core.step(0.3, own_state(20.0, 0.0, math.pi, 0.3), leader, None)
    assert out.state == UgvState.FORMATION and out.counters.no_position == 1


def test_gps_jump_rejected_then_resumes_on_track():
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, gps_dead_reckon_s=0.0))
    t = 0.0
    for k in range(10):
        t = 0.1 * k
        out = core.step(
            t, own_state(20.0 - 0.2 * k, 0.0, math.pi, t), {LEADER: peer(1, 0, 0, t)}, None
        )
        assert out.state == UgvState.FORMATION
    t += 0.1
    jump = core.step(t, own_state(120.0, 0.0, math.pi, t), {LEADER: peer(1, 0, 0, t)}, None)
    assert jump.state == UgvState.HOLD_GPS_JUMP and jump.command.speed_mps == 0.0
    assert jump.counters.gps_rejected == 1
    t += 0.1
    back = core.step(t, own_state(18.0, 0.0, math.pi, t), {LEADER: peer(1, 0, 0, t)}, None)
    assert back.state == UgvState.FORMATION and back.counters.gps_rejected == 1


def test_gps_relocation_accepted_after_consistent_fixes():
    p = UgvCoreParams(sysid=ME, leader_sysid=LEADER, gps_confirm_s=0.2, gps_dead_reckon_s=0.0)
    core = UgvCore(p)
    core.step(0.0, own_state(20.0, 0.0, math.pi, 0.0), {LEADER: peer(1, 0, 0, 0.0)}, None)
    states = []
    for k in range(1, 5):
        t = 0.1 * k
        out = core.step(t, own_state(80.0, 1.0, math.pi, t), {LEADER: peer(1, 0, 0, t)}, None)
        states.append(out.state)
    assert states[:2] == [UgvState.HOLD_GPS_JUMP] * 2
    assert states[2:] == [UgvState.FORMATION] * 2
    assert out.counters.gps_rejected == 3 and out.counters.gps_reacquired == 1


def test_gps_jump_is_bridged_by_dead_reckoning_then_held():
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, gps_dead_reckon_s=1.0))
    v = (-2.0, 0.0)
    out = core.step(0.0, own_state(20.0, 0.0, math.pi, 0.0, v=v), {LEADER: peer(1, 0, 0, 0.0)},
                    None)
    assert out.state == UgvState.FORMATION
    out = core.step(0.5, own_state(50.0, 0.0, math.pi, 0.5, v=v), {LEADER: peer(1, 0, 0, 0.5)},
                    None)
    assert out.state == UgvState.FORMATION and out.counters.gps_dead_reckoned == 1
    assert out.position == pytest.approx((19.0, 0.0))
    assert out.command.speed_mps > 0
    out = core.step(1.5, own_state(50.0, 0.0, math.pi, 1.5, v=v), {LEADER: peer(1, 0, 0, 1.5)},
                    None)
    assert out.state == UgvState.HOLD_GPS_JUMP and out.position is None


def test_repeated_bad_fix_is_not_confirmation():
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, gps_confirm_s=0.2,
                                 gps_dead_reckon_s=0.0))
    core.step(0.0, own_state(20.0, 0.0, math.pi, 0.0), {LEADER: peer(1, 0, 0, 0.0)}, None)
    for k in range(1, 6):  # the same stale fix (same fix time) seen five times
        out = core.step(
            0.1 * k, own_state(80.0, 1.0, math.pi, 0.1), {LEADER: peer(1, 0, 0, 0.1 * k)}, None
        )
    assert out.state == UgvState.HOLD_GPS_JUMP and out.counters.gps_rejected == 1


def test_params_validation():
    with pytest.raises(ValueError):
        UgvCoreParams(sysid=1, role="beta")
    with pytest.raises(ValueError):
        UgvCoreParams(sysid=1, role="convoy", waypoints=((0, 0),))
    with pytest.raises(ValueError):
        UgvCoreParams(sysid=1, leader_sysid=2, tangential="sideways")
    with pytest.raises(ValueError):
        FormationTarget(center=[0, 0], heading=0.0, params=T1, tangential="up")


# --- convoy -----------------------------------------------------------------------------------

ROAD = ((0.0, 0.0), (40.0, 0.0), (40.0, 30.0), (10.0, 40.0))


def test_convoy_follows_road_to_the_end_on_a_bicycle():
    p = UgvCoreParams(sysid=21, role="convoy", waypoints=ROAD, convoy_speed_mps=2.0)
    core = UgvCore(p)
    truck = Bicycle(0.0, -1.5, 0.3)
    dt = 0.05
    worst = 0.0
    t = 0.0
    for _ in range(3000):
        out = core.step(t, truck.state(t), {}, None)
        if out.state == UgvState.CONVOY_DONE:
            break
        truck.step(out.command, dt)
        t += dt
        if t > 5.0:
            s = core.road.project(truck.xy)
            worst = max(worst, float(np.hypot(*(core.road.point_at(s) - truck.xy))))
    assert out.state == UgvState.CONVOY_DONE
    assert out.command.speed_mps == 0.0
    assert np.hypot(truck.x - 10.0, truck.y - 40.0) < p.goal_tolerance_m + 0.5
    assert worst < 2.0  # corner cutting of pure pursuit with a 3 m lookahead
    assert t < 1.3 * core.road.length / p.convoy_speed_mps
    again = core.step(t + 1.0, truck.state(t + 1.0), {}, None)  # latched at the end
    assert again.state == UgvState.CONVOY_DONE


def lead_core(**kw) -> UgvCore:
    return UgvCore(
        UgvCoreParams(
            sysid=21,
            role="convoy",
            waypoints=ROAD,
            convoy_lead=True,
            members=(22, 23),
            clearance_m=3.0,
            min_semi_axis_m=5.0,
            broadcast_tangential="cw",
            **kw,
        )
    )


def test_convoy_lead_broadcasts_elongated_ellipse_when_strung_out():
    members = {
        22: peer(22, 2.0, 0.0, 0.0, v=(1.5, 0.0)),
        23: peer(23, -8.0, 0.0, 0.0, v=(1.5, 0.0)),
        30: peer(30, 100.0, 100.0, 0.0),  # not a member
    }
    out = lead_core().step(0.0, own_state(12.0, 0.0, 0.0, 0.0, v=(1.5, 0.0)), members, None)
    f = out.formation_to_broadcast
    assert f is not None and f.leader == 21 and f.seq == 1 and f.tangential == "cw"
    assert f.enclosing
    assert f.heading == pytest.approx(0.0, abs=1e-9)
    a, b = f.params.semi_axes
    assert a > 1.5 * b and a >= 10.0 + 3.0
    assert f.center == pytest.approx([2.0, 0.0], abs=1e-6)
    assert f.velocity == pytest.approx([1.5, 0.0])
    pts = np.array([[12.0, 0.0], [2.0, 0.0], [-8.0, 0.0]])
    assert np.all(weighted_radius(pts, f.center, f.heading, f.params) < f.params.r_star)
    assert f.params.kappa == T1.kappa and f.params.dr_avoid == T1.dr_avoid


def test_convoy_lead_ellipse_near_circular_when_bunched():
    members = {22: peer(22, 39.0, 1.5, 0.0, v=(0.5, 0.5)), 23: peer(23, 38.0, -0.5, 0.0)}
    out = lead_core().step(0.0, own_state(40.5, 2.0, 1.2, 0.0, v=(0.3, 1.0)), members, None)
    f = out.formation_to_broadcast
    a, b = f.params.semi_axes
    assert f.params.gamma == pytest.approx(1.0, abs=0.15)
    assert min(a, b) >= 5.0


def test_convoy_lead_skips_stale_members_and_counts_broadcasts():
    core = lead_core()
    members = {22: peer(22, 2.0, 0.0, 0.0), 23: peer(23, -30.0, 0.0, 0.0)}
    core.step(0.0, own_state(12.0, 0.0, 0.0, 0.0), members, None)
    members[22] = peer(22, 2.0, 0.0, 5.0)
    out = core.step(5.0, own_state(12.0, 0.0, 0.0, 5.0), members, None)
    f = out.formation_to_broadcast
    assert f.center == pytest.approx([7.0, 0.0], abs=1e-6)  # 23 is stale, 22 and the lead remain
    assert out.counters.formations_broadcast == 2 and f.seq == 2


def test_convoy_follower_broadcasts_nothing_and_needs_no_leader():
    core = UgvCore(UgvCoreParams(sysid=22, role="convoy", waypoints=ROAD))
    out = core.step(0.0, own_state(0.0, 0.0, 0.0), {}, None)
    assert out.state == UgvState.CONVOY and out.formation_to_broadcast is None
    assert out.command.speed_mps > 0


def test_drive_params_flow_through():
    core = beta(drive=DriveParams(max_speed_mps=1.0))
    out = core.step(0.0, own_state(40.0, 0.0, math.pi), {LEADER: peer(LEADER, 0, 0, 0)}, None)
    assert out.command.speed_mps == pytest.approx(1.0)


def test_step_accepts_peer_iterables_and_received_broadcasts():
    from companion.link.fieldbus import FormationBroadcast

    msg = FormationBroadcast(
        sender=LEADER,
        leader_sysid=LEADER,
        seq=7,
        sent_time=0.0,
        received_at=0.0,
        center=np.array([5.0, 0.0]),
        heading=0.2,
        r_star=8.0,
        gamma=0.8,
        dr_in=3.0,
        dr_out=4.0,
        dr_avoid=5.0,
        kappa=1.0,
        eps=1e-4,
        tangential="ccw",
        velocity=None,
        enclosing=False,
    )
    peers = [peer(12, -1.0, 1.0, 0.0), peer(ME, 0.0, 0.0, 0.0)]
    out = beta().step(0.0, own_state(0.0, 0.0, 0.0), peers, msg)
    f = out.formation
    assert f.seq == 7 and f.tangential == "ccw" and f.velocity == pytest.approx([0.0, 0.0])
    assert f.params.r_star == 8.0 and f.params.gamma == 0.8
    expected = field_vector(
        np.zeros(2), f.center, 0.2, f.params, np.array([[-1.0, 1.0]]), tangential="ccw"
    )
    assert out.field_vector == pytest.approx(expected)


def test_slow_convoy_is_not_stopped_by_the_field_dead_band():
    p = UgvCoreParams(sysid=22, role="convoy", waypoints=ROAD, convoy_speed_mps=0.05)
    out = UgvCore(p).step(0.0, own_state(0.0, 0.0, 0.0), {}, None)
    assert out.command.speed_mps == pytest.approx(0.05)
