"""Peer table: staleness, own id, out-of-order and reboots; the field bus feeding it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from link_helpers import ORIGIN, Params

from companion.link.fieldbus import FieldBus, RateTimer
from companion.link.peers import PeerTable
from companion.link.transport import MemoryEndpoint, MemoryLink
from companion.state import VehicleState

Z = np.zeros(3)


def test_staleness():
    t = PeerTable(own_sysid=10)
    t.update(1, np.array([1.0, 0, 0]), Z, 0.0, sent_time=5.0, received_at=100.0)
    t.update(2, np.array([2.0, 0, 0]), Z, 0.0, sent_time=5.0, received_at=100.8)
    assert [p.sysid for p in t.fresh(101.0, timeout=1.0)] == [1, 2]
    assert [p.sysid for p in t.fresh(101.5, timeout=1.0)] == [2]
    assert t.stale(101.5, 1.0) == [1]
    assert t.is_fresh(2, 101.5, 1.0) and not t.is_fresh(1, 101.5, 1.0)
    assert not t.is_fresh(3, 101.5, 1.0)
    assert t.get(1).age(101.5) == pytest.approx(1.5)


def test_own_sysid_ignored():
    t = PeerTable(own_sysid=10)
    assert not t.update(10, Z, Z, 0.0, 1.0, 1.0)
    assert len(t) == 0 and t.stats.own_ignored == 1


def test_out_of_order_dropped_and_counted():
    t = PeerTable(own_sysid=10)
    assert t.update(1, np.array([1.0, 0, 0]), Z, 0.0, sent_time=2.0, received_at=10.0)
    assert not t.update(1, np.array([9.0, 0, 0]), Z, 0.0, sent_time=1.9, received_at=10.01)
    assert not t.update(1, np.array([9.0, 0, 0]), Z, 0.0, sent_time=2.0, received_at=10.02)
    assert t.get(1).position[0] == 1.0
    assert t.stats.out_of_order == 2
    assert t.update(1, np.array([3.0, 0, 0]), Z, 0.0, sent_time=2.1, received_at=10.1)
    assert t.get(1).position[0] == 3.0 and t.get(1).sent_time == 2.1


def test_rebooted_sender_is_taken_back():
    t = PeerTable(own_sysid=10, reboot_jump=5.0, resync_after=2.0)
    t.update(1, Z, Z, 0.0, sent_time=600.0, received_at=10.0)
    assert t.update(1, Z, Z, 0.0, sent_time=0.5, received_at=11.0)
    assert t.stats.reboots == 1
    t.update(2, Z, Z, 0.0, sent_time=3.0, received_at=10.0)
    assert not t.update(2, Z, Z, 0.0, sent_time=1.0, received_at=11.0)
    assert t.update(2, Z, Z, 0.0, sent_time=1.2, received_at=12.5)


def test_rate_timer():
    r = RateTimer(10.0)
    ticks = [t for t in np.arange(0.0, 1.0001, 0.01) if r.due(float(t))]
    assert len(ticks) == 10 or len(ticks) == 11
    assert r.due(5.0) and not r.due(5.05) and r.due(5.1)
    with pytest.raises(ValueError):
        RateTimer(0.0)


def _bus_pair():
    a, b = MemoryLink.pair()
    return FieldBus(a, 1, geo=ORIGIN), FieldBus(b, 2, geo=ORIGIN)


def test_position_broadcast_round_trip():
    alpha, beta = _bus_pair()
    state = VehicleState(
        position=np.array([25.0, -40.0, 12.0]),
        velocity=np.array([3.0, -1.0, 0.5]),
        heading=math.radians(30.0),
    )
    alpha.broadcast_position(state, now=10.0)
    alpha.broadcast_position(state, now=10.1)
    (msg, _) = beta.poll(now=10.2)
    assert msg.get_type() == "GLOBAL_POSITION_INT"
    assert msg.vx == 100 * -1 and msg.vy == 300 and msg.vz == -50
    assert msg.hdg == 6000
    assert msg.relative_alt == pytest.approx(12000, abs=2)
    peer = beta.peers.get(1)
    assert np.linalg.norm(peer.position - state.position) < 0.02
    assert np.allclose(peer.velocity, state.velocity)
    assert peer.heading == pytest.approx(state.heading, abs=1e-3)
    assert peer.sent_time == pytest.approx(0.1) and peer.received_at == 10.2
    assert beta.stats.positions == 2 and beta.peers.stats.accepted == 2


def test_position_without_heading_uses_ground_track():
    alpha, beta = _bus_pair()
    msg = alpha.endpoint.mav.global_position_int_encode(1000, 473977420, 85455940, 488000, 0,
                                                        100, 0, 0, 65535)
    alpha.endpoint.send(msg)
    beta.poll(1.0)
    assert beta.peers.get(1).heading == pytest.approx(math.pi / 2)


def test_formation_broadcast_round_trip_and_ordering():
    alpha, beta = _bus_pair()
    alpha.broadcast_formation(1.0, np.array([10.0, 20.0]), 0.4, Params, tangential="ccw",
                              velocity=np.array([1.0, 0.5]))
    beta.poll(1.05)
    f = beta.formation(1, now=1.5, timeout=1.0)
    assert f is not None and f.leader_sysid == 1 and f.sender == 1 and f.seq == 0
    assert np.linalg.norm(f.center[:2] - [10.0, 20.0]) < 0.02
    assert f.heading == pytest.approx(0.4) and f.tangential == "ccw"
    assert (f.r_star, f.gamma, f.dr_in, f.dr_out, f.dr_avoid) == (7.0, 0.5, 3.0, 4.0, 5.0)
    assert f.a == 7.0 and f.b == 14.0
    assert np.allclose(f.velocity, [1.0, 0.5]) and not f.enclosing
    assert beta.formation(1, now=3.0, timeout=1.0) is None

    alpha.broadcast_formation(2.0, np.zeros(2), 0.0, f, enclosing=True)
    beta.poll(2.0)
    g = beta.formations[1]
    assert g.seq == 1 and g.velocity is None and g.enclosing and g.tangential == "rear"


def test_formation_out_of_order_dropped():
    alpha, beta = _bus_pair()
    frames = []
    alpha.endpoint.deliver = frames.append
    alpha.broadcast_formation(1.0, np.zeros(2), 0.0, Params)
    alpha.broadcast_formation(2.0, np.ones(2), 0.0, Params)
    for f in reversed(frames):
        beta.endpoint.inject(f)
    beta.poll(2.0)
    assert beta.formations[1].seq == 1
    assert beta.stats.formations_out_of_order == 1


def test_own_broadcasts_echoed_by_the_network_are_ignored():
    loop = MemoryEndpoint()
    loop.deliver = loop.inject
    bus = FieldBus(loop, 3, geo=ORIGIN)
    bus.broadcast_heartbeat(0.0)
    bus.broadcast_position(VehicleState(), 0.0)
    bus.broadcast_formation(0.0, np.zeros(2), 0.0, Params)
    bus.poll(0.1)
    assert len(bus.peers) == 0 and bus.formations == {} and bus.stats.own_ignored == 3


def test_heartbeats_and_non_finite_inputs():
    alpha, beta = _bus_pair()
    alpha.broadcast_heartbeat(0.0)
    alpha.broadcast_position(VehicleState(position=np.array([np.nan, 0, 0])), 0.0)
    alpha.broadcast_formation(0.0, np.zeros(2), float("inf"), Params)
    beta.poll(0.5)
    assert beta.heartbeats == {1: 0.5}
    assert alpha.stats.invalid == 2 and len(beta.peers) == 0
    with pytest.raises(ValueError):
        alpha.broadcast_formation(0.0, np.zeros(2), 0.0, Params, tangential="sideways")
    counters = beta.counters()
    assert counters["bus_heartbeats"] == 1 and counters["link_received"] == 1
