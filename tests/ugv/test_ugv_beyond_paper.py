"""The UGV core and drive beyond the paper (docs/equations.md, "Beyond the paper"): the
lateral-acceleration limit, the held formation heading, the band-centring spring and the
avoidance margins from the accuracy each receiver reports (and the path of that accuracy from
GPS_RAW_INT to the peer table), and the configuration that selects them."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from ugv_helpers import own_state, peer

from companion.config import ConfigError, load_config
from companion.formation import PAPER, BeyondPaper, FormationParams, pair_margin
from companion.link.dialect import hybridswarm as mavlink
from companion.link.geo import GeoFrame
from companion.link.peers import PeerTable
from companion.link.vehicle import VehicleTelemetry
from companion.ugv.core import FormationTarget, UgvCore, UgvCoreParams, UgvState
from companion.ugv.drive import DriveParams, drive_command, drive_one

REPO = Path(__file__).resolve().parents[2]
LEADER, ME = 1, 11
T1 = FormationParams.table1()
LIMITED = DriveParams(max_lateral_accel_mps2=4.0)
UNLIMITED = DriveParams(max_lateral_accel_mps2=math.inf)


def lateral(cmd, speed: float, p: DriveParams) -> float:
    return speed * speed * math.tan(abs(cmd.steering_rad)) / p.wheelbase_m


@pytest.mark.parametrize("err_deg", [15.0, 40.0, 80.0])
def test_steering_asks_no_more_lateral_acceleration_than_the_limit(err_deg):
    v = (math.cos(math.radians(err_deg)) * 2.0, math.sin(math.radians(err_deg)) * 2.0)
    for moving in (0.0, 1.5, 3.0):
        cmd = drive_one(*v, 0.0, 0.0, 0.0, False, None, LIMITED, moving)
        speed = max(abs(cmd.speed_mps), moving)
        assert lateral(cmd, speed, LIMITED) <= 4.0 + 1e-9
        free = drive_one(*v, 0.0, 0.0, 0.0, False, None, UNLIMITED, moving)
        # the same turn direction; slower or wider only
        assert math.copysign(1.0, cmd.steering_rad) == math.copysign(1.0, free.steering_rad)
        assert abs(cmd.steering_rad) <= abs(free.steering_rad) + 1e-12
        assert cmd.speed_mps <= free.speed_mps + 1e-12
    # rolling at 3 m/s into an 80-degree error: the paper-era law asks for ~14 m/s^2
    hard = (math.cos(math.radians(80)) * 2.0, math.sin(math.radians(80)) * 2.0)
    free = drive_one(*hard, 0.0, 0.0, 0.0, False, None, UNLIMITED, 3.0)
    assert lateral(free, 3.0, UNLIMITED) > 10.0


def test_full_lock_is_kept_at_low_speed_and_batch_matches_single():
    assert LIMITED.steer_limit(0.5) == LIMITED.max_steer_rad
    assert LIMITED.steer_limit(3.0) == pytest.approx(math.atan(0.335 * 4.0 / 9.0))
    rng = np.random.default_rng(5)
    vecs = rng.uniform(-2, 2, (40, 2))
    heads = rng.uniform(-3, 3, 40)
    moving = rng.uniform(0, 3, 40)
    batch = drive_command(vecs, heads, LIMITED, moving_mps=moving)
    for k in range(40):
        one = drive_command(vecs[k], float(heads[k]), LIMITED, moving_mps=float(moving[k]))
        assert batch.steering_rad[k] == pytest.approx(one.steering_rad, abs=1e-12)
        assert batch.speed_mps[k] == pytest.approx(one.speed_mps, abs=1e-12)
    with pytest.raises(ValueError, match="max_lateral_accel"):
        DriveParams(max_lateral_accel_mps2=0.0)


def _target(heading: float, t: float) -> FormationTarget:
    return FormationTarget(center=[0.0, 0.0], heading=heading, params=T1, leader=LEADER,
                           seq=1, received_at=t)


def test_stale_formation_keeps_the_broadcast_heading_where_the_paper_took_the_yaw():
    """Broadcast north; then FORMATION stale while the leader's position (yaw east, still)
    stays fresh."""
    rate = math.radians(10.0)
    held = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER,
                                 beyond=BeyondPaper(heading_rate=rate, heading_hold_s=3.0)))
    paper = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    for core in (held, paper):
        out = core.step(0.0, own_state(-8.0, 0.0, 0.0, 0.0),
                        {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}, _target(math.pi / 2, 0.0))
        assert out.formation.heading == pytest.approx(math.pi / 2)
    headings = {}
    for core, name in ((held, "held"), (paper, "paper")):
        seen = []
        for k in range(1, 61):
            t = 0.1 * k
            out = core.step(t, own_state(-8.0, 0.0, 0.0, t),
                            {LEADER: peer(LEADER, 0.0, 0.0, t)}, _target(math.pi / 2, 0.0))
            assert out.state is not UgvState.HOLD_LEADER_LOST
            seen.append(out.formation.heading)
        headings[name] = np.array(seen)
    # the paper-era fallback: the leader's yaw (east) as soon as the broadcast is stale
    assert headings["paper"][-1] == pytest.approx(0.0)
    # held: north until 1 s (stale) + 3 s (hold); then toward east at 10 deg/s
    t = 0.1 * np.arange(1, 61)
    assert np.allclose(headings["held"][t <= 4.0], math.pi / 2)
    assert headings["held"][-1] == pytest.approx(math.pi / 2 - rate * 2.0, abs=rate * 0.11)
    assert np.all(np.abs(np.diff(headings["held"])) <= rate * 0.1 + 1e-9)


def test_held_ring_is_the_last_broadcast_one():
    p = FormationParams.from_axes(10.0, 5.0)
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER,
                                 beyond=BeyondPaper(heading_rate=0.2, heading_hold_s=5.0)))
    b = FormationTarget(center=[0.0, 0.0], heading=0.4, params=p, tangential="cw",
                        leader=LEADER, seq=3, received_at=0.0)
    core.step(0.0, own_state(-8.0, 0.0, 0.0, 0.0), {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}, b)
    out = core.step(2.0, own_state(-8.0, 0.0, 0.0, 2.0), {LEADER: peer(LEADER, 1.0, 0.0, 2.0)},
                    b)
    assert out.formation.params == p and out.formation.tangential == "cw"
    assert out.formation.center == pytest.approx([1.0, 0.0])


def test_margins_come_from_the_reported_accuracies():
    bp = BeyondPaper(accuracy_sigmas=2.0, accuracy_correlation=0.5)
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, beyond=bp))
    plain = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    own = own_state(-8.0, 0.0, 0.0, 0.0)
    own.h_acc = 1.0
    q = peer(12, -8.0, 6.5, 0.0)
    q.h_acc = 2.0
    peers = {LEADER: peer(LEADER, 0.0, 0.0, 0.0), 12: q}
    wide = core.step(0.0, own, peers, _target(0.0, 0.0))
    narrow = plain.step(0.0, own, peers, _target(0.0, 0.0))
    # 6.5 m is outside the paper's 5 m but inside 5 m + pair_margin(1, 2, 2, 0.5) = 8.5 m
    assert pair_margin(1.0, 2.0, 2.0, 0.5) == pytest.approx(2.0 * math.sqrt(3.0))
    assert wide.field_vector[1] < narrow.field_vector[1] - 0.5


def test_gps_raw_int_accuracy_reaches_the_state_and_the_peer_table():
    geo = GeoFrame(47.397742, 8.545594, 488.0)
    tel = VehicleTelemetry(geo, autopilot_sysid=1)
    raw = mavlink.MAVLink_gps_raw_int_message(1_000_000, 3, 473977420, 85455940, 488000, 90,
                                              140, 0, 0, 12, 0, 2123, 2800, 100, 0, 0)
    raw._header = mavlink.MAVLink_header(raw.id, srcSystem=1, srcComponent=1)
    tel.update(raw, 1.0)
    assert tel.state(1.0).h_acc == pytest.approx(2.123)
    assert tel.gps_raw is raw
    table = PeerTable(own_sysid=2)
    table.set_accuracy(3, 0.014)
    table.update(3, np.zeros(3), np.zeros(3), 0.0, 1.0, 1.0)
    table.update(4, np.zeros(3), np.zeros(3), 0.0, 1.0, 1.0)
    table.set_accuracy(4, 2.1)
    table.set_accuracy(2, 9.0)
    assert table.get(3).h_acc == pytest.approx(0.014) and table.get(4).h_acc == 2.1
    assert 2 not in table
    table.set_accuracy(4, 0.0)
    assert math.isnan(table.get(4).h_acc)


def load_config_text(tmp_path: Path, text: str):
    path = tmp_path / "formation.yaml"
    path.write_text(text)
    return load_config(path)


def test_config_defaults_are_robust_and_paper_selects_the_pure_form(tmp_path):
    cfg = load_config(REPO / "configs" / "fleet" / "ugv-2.yaml")
    robust = UgvCoreParams.from_config(cfg)
    assert robust.beyond.centering > 0 and robust.beyond.accuracy_sigmas > 0
    assert robust.beyond.heading_rate == pytest.approx(math.radians(10.0))
    assert robust.drive.max_lateral_accel_mps2 == 4.0
    text = ("kind: formation\nr_star: 7.0\ngamma: 0.5\nkappa: 1.0\ndr_in: 3.0\ndr_out: 4.0\n"
            "dr_avoid: 5.0\neps: 1.0e-4\n")
    shipped = load_config(REPO / "configs" / "formation" / "table1.yaml").beyond_paper
    assert shipped == load_config_text(tmp_path, text).beyond_paper  # the file states defaults
    (tmp_path / "paper.yaml").write_text(text + "beyond_paper: paper\n")
    paper = load_config(tmp_path / "paper.yaml").beyond_paper.to_params()
    assert paper == PAPER
    (tmp_path / "bad.yaml").write_text(text + "beyond_paper: {centering_gain: 1.5}\n")
    with pytest.raises(ConfigError, match=r"bad.yaml:\d+: beyond_paper.centering_gain"):
        load_config(tmp_path / "bad.yaml")
    (tmp_path / "word.yaml").write_text(text + "beyond_paper: robust\n")
    with pytest.raises(ConfigError, match="'paper'"):
        load_config(tmp_path / "word.yaml")


def test_the_spring_keeps_off_the_edges_by_the_uncertainty_relative_to_the_leader():
    """A truck 2 m inside the outer edge, behind the leader: outside the spring's least reach
    (half the half-width, 1.75 m; the paper's flat band there) when truck and leader have
    receivers of one class (centimetre or metre: their errors are mostly shared); with a
    metre receiver behind a centimetre leader, or a leader that reports none, the spring
    reaches it and pulls it in."""
    bp = BeyondPaper(centering=1.0, accuracy_sigmas=2.0, accuracy_correlation=0.95)
    pulls = {}
    for name, own_acc, lead_acc in (("rtk", 0.014, 0.014), ("standard", 2.12, 2.12),
                                    ("standard behind rtk", 2.12, 0.014),
                                    ("leader unknown", 2.12, math.nan)):
        core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, beyond=bp))
        own = own_state(-9.0, 0.0, 0.0, 0.0)
        own.h_acc = own_acc
        lead = peer(LEADER, 0.0, 0.0, 0.0)
        lead.h_acc = lead_acc
        pulls[name] = core.step(0.0, own, {LEADER: lead}, _target(0.0, 0.0)).field_vector[0]
    paper = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER)).step(
        0.0, own_state(-9.0, 0.0, 0.0, 0.0), {LEADER: peer(LEADER, 0.0, 0.0, 0.0)},
        _target(0.0, 0.0)).field_vector[0]
    assert pulls["rtk"] == pytest.approx(paper)
    assert pulls["standard"] == pytest.approx(paper)
    assert pulls["standard behind rtk"] > paper + 0.3
    assert pulls["leader unknown"] >= pulls["standard behind rtk"]


def test_a_small_correction_behind_is_waited_for_not_looped_to():
    behind = (-0.2, 0.05)  # |v_d| = 1.5 * 0.21 = 0.31 m/s, almost straight behind
    wait = drive_one(*behind, 0.0, 0.0, 0.0, False, None, DriveParams(behind_min_mps=0.6))
    loop = drive_one(*behind, 0.0, 0.0, 0.0, False, None, DriveParams(behind_min_mps=0.0))
    assert (wait.steering_rad, wait.speed_mps) == (0.0, 0.0) and not wait.settled
    assert abs(loop.steering_rad) == pytest.approx(DriveParams().max_steer_rad)
    assert loop.speed_mps > 0
    # a large one behind is still looped to, and one ahead is never waited for
    far = drive_one(-2.0, 0.2, 0.0, 0.0, 0.0, False, None, DriveParams(behind_min_mps=0.6))
    ahead = drive_one(0.2, 0.05, 0.0, 0.0, 0.0, False, None, DriveParams(behind_min_mps=0.6))
    assert far.speed_mps > 0 and ahead.speed_mps > 0
    batch = drive_command(np.array([behind, (-2.0, 0.2)]), 0.0, DriveParams(behind_min_mps=0.6))
    assert list(batch.speed_mps) == [0.0, far.speed_mps]
    with pytest.raises(ValueError, match="behind_min_mps"):
        DriveParams(behind_min_mps=-0.1)


def test_a_silent_peer_is_avoided_where_it_was_last_seen_for_peer_memory_s():
    """A neighbour 3 m away (inside dR_avoid = 5 m) goes silent at t = 0 (its daemon died; its
    truck stands there). With ``peer_memory_s`` the truck keeps being pushed away from that
    spot until the memory ends; with 0 (the paper-era) the push stops with the peer timeout."""
    def push(core: UgvCore, t: float, with_peer: bool) -> float:
        peers = {LEADER: peer(LEADER, 0.0, 0.0, t)}
        if with_peer:
            peers[7] = peer(7, -8.0, 3.0, t)
        return float(core.step(t, own_state(-8.0, 0.0, 0.0, t), peers, None).field_vector[1])

    remembers = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, peer_memory_s=30.0))
    forgets = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    alone = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    assert push(remembers, 0.0, True) == pytest.approx(push(forgets, 0.0, True))
    base = push(alone, 10.0, False)
    # 10 s of silence: still pushed away (south, -y) from the standing neighbour
    assert push(remembers, 10.0, False) < base - 0.1
    assert push(forgets, 10.0, False) == pytest.approx(base)
    assert push(remembers, 31.0, False) == pytest.approx(push(alone, 31.0, False))
    with pytest.raises(ValueError, match="peer_memory_s"):
        UgvCoreParams(sysid=ME, leader_sysid=LEADER, peer_memory_s=-1.0)


def test_a_far_truck_closes_at_its_top_speed_and_enters_the_band_at_the_papers():
    """The paper's field has unit magnitude outside the band: 120 m out, a truck drives at
    speed_gain (1.5 m/s of DriveParams' default). With the approach stretch it drives at its
    3 m/s limit; just outside the band's outer edge the two agree."""
    fast = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER,
                                 beyond=BeyondPaper(approach_gain=0.25)))
    paper = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    leader = {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}
    far = own_state(-120.0, 0.0, 0.0, 0.0)
    assert paper.step(0.0, far, leader, _target(0.0, 0.0)).command.speed_mps == pytest.approx(
        1.5, abs=0.01)
    assert fast.step(0.0, far, leader, _target(0.0, 0.0)).command.speed_mps == pytest.approx(3.0)
    edge = own_state(-11.2, 0.0, 0.0, 0.0)
    fast, paper = (UgvCore(dataclasses.replace(c.params)) for c in (fast, paper))
    a = fast.step(0.0, edge, leader, _target(0.0, 0.0)).command.speed_mps
    b = paper.step(0.0, edge, leader, _target(0.0, 0.0)).command.speed_mps
    assert a == pytest.approx(b * 1.05, rel=0.01)


def test_a_truck_on_a_turning_ring_is_fed_the_velocity_of_its_place_on_it():
    """The ring turns CCW at 0.1 rad/s about a still centre; the truck sits on it at the ring's
    side (0, 14) (r = R*, tangential mode none: the field there is about zero), facing west,
    the way its place moves. With the turn feed-forward it is told to drive at omega x 14 m
    = 1.4 m/s; the paper's follower stays in its dead band until the ring has turned away."""
    omega = 0.1
    turning = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER,
                                    beyond=BeyondPaper(turn_feed_forward=True)))
    paper = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER))
    leader = {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}
    own = own_state(0.0, 14.0, math.pi)
    speeds = {"turning": [], "paper": []}
    for k in range(41):
        t = 0.05 * k
        target = FormationTarget(center=[0.0, 0.0], heading=omega * t, params=T1,
                                 tangential="none", leader=LEADER, seq=k, received_at=t)
        speeds["turning"].append(turning.step(t, own, leader, target).command.speed_mps)
        speeds["paper"].append(paper.step(t, own, leader, target).command.speed_mps)
    assert speeds["turning"][-1] == pytest.approx(omega * 14.0, rel=0.05)
    assert max(abs(v) for v in speeds["paper"]) < 0.2
    assert speeds["turning"][0] == pytest.approx(speeds["paper"][0], abs=1e-12)


def test_a_truck_waits_rather_than_back_toward_or_drive_at_an_unheard_neighbour():
    """A truck just inside the band's inner edge is pushed gently outward, behind it: with
    ``reverse_allowed`` it backs up. A neighbour 5.8 m behind that has just gone silent (its
    daemon died; between the peer and the leader timeouts the field does not avoid it) stops
    the backing while it is within dR_avoid + ``stop_clearance_m``. The same neighbour ahead
    of a truck that drives forward stops it too; one heard is left to the field."""
    def command(core: UgvCore, x: float, heading: float, t: float, peer_x: float | None):
        peers = {LEADER: peer(LEADER, 0.0, 0.0, t)}
        if peer_x is not None:
            peers[7] = peer(7, peer_x, 0.0, t)
        return core.step(t, own_state(x, 0.0, heading, t), peers, None).command

    def core(clearance: float) -> UgvCore:
        drive = DriveParams(reverse_allowed=True, behind_min_mps=1.0,
                            stop_clearance_m=clearance)
        return UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, peer_memory_s=30.0,
                                     leader_timeout=3.0, peer_timeout=1.0, drive=drive))

    backs, waits = core(0.0), core(1.0)
    for c in (backs, waits):
        assert command(c, -4.5, 0.0, 0.0, -10.3).speed_mps > 0  # pushed away from it
    assert command(backs, -4.5, 0.0, 2.0, None).speed_mps < 0  # 5.8 m > 5 m + 0
    stop = command(waits, -4.5, 0.0, 2.0, None)
    assert (stop.steering_rad, stop.speed_mps) == (0.0, 0.0)  # 5.8 m < 5 m + 1 m
    # far outside the band, driving east toward the ring, 6.5 m behind a neighbour that goes
    # silent; 2 s later the truck is 5.5 m from where it was last heard
    ahead = core(1.0)
    assert command(ahead, -20.0, 0.0, 0.0, -13.5).speed_mps > 0
    assert command(ahead, -19.0, 0.0, 2.0, None).speed_mps == 0.0
    # silent for longer than the burst: avoided where last seen, the field backs the truck off
    assert command(ahead, -19.0, 0.0, 5.0, None).speed_mps < 0


def test_a_truck_follows_an_unheard_neighbour_that_drives_on_at_its_speed():
    """Far outside the band, driving east toward the ring at about 0.9 m/s, 6.5 m behind a
    neighbour that drives east at 0.5 m/s and goes silent (a radio burst). 2 s later the truck
    has come 2.5 m and the neighbour is taken 1 m farther on, where its last velocity carries
    it, 5 m ahead (within dR_avoid + 1 m): the truck drives on at 0.5 m/s, as fast as the
    neighbour opens the gap (it stopped for the whole burst before: speed=3 seed 105 of the
    generality campaign, a 2.8 s stop at 111 s and 5 s out of the band). A neighbour last
    heard standing still stops it (the test above)."""
    drive = DriveParams(stop_clearance_m=1.0)
    core = UgvCore(UgvCoreParams(sysid=ME, leader_sysid=LEADER, peer_memory_s=30.0,
                                 leader_timeout=3.0, peer_timeout=1.0, drive=drive))
    leader = peer(LEADER, 0.0, 0.0, 0.0)
    peers = {LEADER: leader, 7: peer(7, -13.5, 0.0, 0.0, v=(0.5, 0.0))}
    first = core.step(0.0, own_state(-20.0, 0.0, 0.0, 0.0), peers, None).command
    assert first.speed_mps > 0.8
    later = core.step(2.0, own_state(-17.5, 0.0, 0.0, 2.0),
                      {LEADER: peer(LEADER, 0.0, 0.0, 2.0)}, None).command
    assert later.speed_mps == pytest.approx(0.5)
