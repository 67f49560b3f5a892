"""The parts of a real-time run that need no process: the files the run writes for its processes
(sitl.realtime.configs), a scenario's members (sitl.realtime.members), the vehicles' world draws
(sitl.vehicle_main against sitl.world.World), the truth record, the observer file and the tlog
tap and merge (sitl.realtime.recording, observed, tlogs), and the radio's counters as trace
links (sitl.realtime.traces)."""

from __future__ import annotations

import io
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from companion.config import load_config
from companion.link.dialect import hybridswarm as mavlink
from sitl.model_params import load_vehicle
from sitl.realtime.configs import write_config, write_model
from sitl.realtime.members import scenario_members
from sitl.realtime.observed import Observed, read_observed
from sitl.realtime.recording import TruthRecorder, read_truth
from sitl.realtime.tlogs import TappedEndpoint, frames, merge_tlogs
from sitl.realtime.traces import radio_links
from sitl.scenario_load import scenario_vehicles
from sitl.sensors import sensor_suite
from sitl.tlog import TlogWriter, iter_records
from sitl.truth import Truth
from sitl.vehicle_main import build_parser, make_world
from sitl.world import World, load_scenario

REPO = Path(__file__).resolve().parents[2]
FIELD = REPO / "configs" / "scenarios" / "field-experiment.yaml"
CONVOY = REPO / "configs" / "scenarios" / "convoy-protection.yaml"


@pytest.fixture(scope="module")
def field():
    return load_scenario(FIELD)


def test_members_carry_the_scenarios_flight_plan_and_overrides(field):
    members = scenario_members(field)
    assert [m.index for m in members] == [0, 1, 2, 3]
    alpha = members[0].resolved
    # the scenario's route, not the 30 m square of configs/fleet/uav-1.yaml
    assert tuple(alpha.flight_plan.waypoints[0]) == (95.0, 0.0, 10.0)
    assert all(m.resolved_model.sensors.gps.class_ == "rtk" for m in members)  # overrides:
    assert members[2].start == (-18.0, -14.0) and members[2].heading_deg == pytest.approx(30.0)
    assert all(m.host is None for m in members)


def test_a_swarm_shares_a_vehicle_process_per_ten():
    members = scenario_members(load_scenario(CONVOY, {"swarms.0.count": 10}))
    assert len(members) == 13
    assert {m.host for m in members[:3]} == {None}
    assert {m.host for m in members[3:]} == {"swarm-0-0"}
    assert [int(m.resolved.vehicle.sysid) for m in members[3:]] == list(range(1, 11))
    hosts = [m.host for m in scenario_members(load_scenario(CONVOY))[3:]]
    assert hosts == [f"swarm-0-{k // 10}" for k in range(40)]


def test_written_config_and_model_read_back_equal(field, tmp_path):
    member = scenario_members(field)[1]
    path = write_config(member.resolved, tmp_path / "ugv.yaml", vehicle_port=40001,
                        bus_port=40002, radio_port=40003)
    cfg = load_config(path)
    assert cfg.links.vehicle.connection == "udpout:127.0.0.1:40001"
    assert cfg.links.bus.bind == "127.0.0.1:40002"
    assert list(cfg.links.bus.send_to) == ["127.0.0.1:40003"]
    assert cfg.model_copy(update={"links": member.resolved.links}) == member.resolved
    model = load_vehicle(write_model(member.resolved_model, tmp_path / "model.yaml"))
    assert model.params == member.resolved_model.params
    assert model.sensors == member.resolved_model.sensors


def test_a_world_vehicle_draws_what_the_lockstep_world_draws(field):
    """``--world-seed``: the wind, the common GNSS error and each vehicle's sensor generator
    are the lockstep world's for the seed (sitl.world.World spawns them in that order)."""
    world = World(field, seed=11)
    args = build_parser().parse_args(["--model", "rover", "--mavlink", "udpin:127.0.0.1:0",
                                      "--world-seed", "11"])
    ours = make_world(args)
    assert ours.gnss_common.at(42.5) == world.gnss_common.at(42.5)
    third = scenario_vehicles(field)[2]
    gps = sensor_suite(third.model.sensors, ours.sensor_rng(2), ours.gnss_common)["gps"]
    theirs = world.units[third.sysid].sim.sensors["gps"]
    truth = Truth(position=np.array([3.0, 4.0, 0.0]))
    for t in (0.0, 0.2, 0.4):
        assert gps.sample(t, truth) == theirs.sample(t, truth)
    with pytest.raises(ValueError, match="world order"):
        ours.sensor_rng(1)
    # the convoy's gusty wind (convoy-protection.yaml: 2 m/s east, 0.6 m/s gusts, L = 90 m)
    convoy = World(load_scenario(CONVOY), seed=5)
    windy = make_world(build_parser().parse_args([
        "--model", "copter", "--mavlink", "x", "--world-seed", "5", "--wind-mean=2,0,0",
        "--wind-gust=0.6,0.6,0.3", "--wind-length=90,90,15", "--wind-evolution", "60"]))
    for x, y, t in ((10.0, 5.0, 3.0), (-40.0, 20.0, 90.0)):
        gust = windy.wind.at(x, y, t)
        assert gust == convoy.wind.at(x, y, t) and gust != (2.0, 0.0, 0.0)


class _Vehicle:
    def __init__(self) -> None:
        self.truth = Truth(position=np.array([1.0, 2.0, 3.0]), heading=0.5, rotor_rpm=1500.0)
        self.outputs = {1: 1400, 3: 1600, 8: 1900}


def test_truth_record_reads_back_at_its_rate_and_skips_a_cut_line(tmp_path):
    clock = iter(np.arange(100.0, 200.0, 0.01))
    recorder = TruthRecorder(_Vehicle(), tmp_path / "v.jsonl", 10.0, clock=lambda: next(clock))
    for k in range(101):
        recorder.sample(k * 0.005)  # 200 Hz physics, 10 Hz record
    recorder.close()
    with open(tmp_path / "v.jsonl", "a", encoding="utf-8") as f:
        f.write('{"t": 1.0, "s": 0.6, "p": [1, 2')  # a process killed mid-line
    samples = read_truth(tmp_path / "v.jsonl")
    np.testing.assert_allclose(samples.sim_times, np.arange(0.0, 0.51, 0.1))
    assert samples.position.shape == (6, 3) and samples.position[0].tolist() == [1.0, 2.0, 3.0]
    assert samples.channel(8).tolist() == [1900.0] * 6 and samples.channel(2).tolist() == [0.0] * 6
    assert samples.rotor_rpm[0] == 1500.0 and not samples.crashed.any()


class _Node:
    def __init__(self) -> None:
        self.own = SimpleNamespace(position=np.array([4.0, 5.0, 6.0]), valid=False)
        self.last_output = None
        self.steps = 0

    def step(self, now: float) -> str:
        self.steps += 1
        self.own.valid = self.steps > 1
        self.last_output = SimpleNamespace(target=SimpleNamespace(x=1.0, y=2.0, z=10.0))
        return "out"


def test_observed_node_logs_its_own_view_and_is_otherwise_the_node(tmp_path):
    path = tmp_path / "o.jsonl"
    with open(path, "w", encoding="utf-8") as out:
        node = _Node()
        observed = Observed(node, out)
        assert observed.step(0.0) == "out"
        observed.__dict__["_next"] = 0.0  # the next step is logged too
        observed.step(0.1)
        observed.flag = 3
    assert node.flag == 3 and observed.steps == 2
    times, own, target = read_observed(path)
    assert len(times) == 2 and np.isnan(own[0]).all() and own[1].tolist() == [4.0, 5.0, 6.0]
    assert target.tolist() == [[1.0, 2.0, 10.0]] * 2


def _heartbeat(sysid: int) -> bytes:
    mav = mavlink.MAVLink(io.BytesIO(), srcSystem=sysid, srcComponent=1)
    return mav.heartbeat_encode(mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                                0, 0, 0).pack(mav)


class _Endpoint:
    datagram = True

    def __init__(self, incoming: list[bytes]) -> None:
        self.incoming = incoming
        self.sent: list[bytes] = []

    def send_bytes(self, data: bytes) -> None:
        self.sent.append(data)

    def recv_bytes(self) -> list[bytes]:
        out, self.incoming = self.incoming, []
        return out


def test_tapped_link_splits_datagrams_into_frames_and_merge_orders_them(tmp_path):
    a, b = _heartbeat(2), _heartbeat(255)
    assert list(frames(a + b + b"\x00\x01")) == [a, b]  # trailing bytes start no frame
    stamps = iter([10.0, 11.0, 12.5])
    with TlogWriter(tmp_path / "v.tlog", epoch_s=0.0) as tlog:
        tapped = TappedEndpoint(_Endpoint([b]), tlog, clock=lambda: next(stamps))
        tapped.send_bytes(a + a)
        assert tapped.recv_bytes() == [b]
        tapped.send_bytes(a)
    assert tapped.inner.sent == [a + a, a]
    with TlogWriter(tmp_path / "bus.tlog", epoch_s=0.0) as tlog:
        tlog.write(10.5, b)
        tlog.write(13.0, b)
    merged = tmp_path / "all.tlog"
    assert merge_tlogs([tmp_path / "bus.tlog", tmp_path / "v.tlog", tmp_path / "none"],
                       merged) == 6
    records = list(iter_records(merged))
    assert [u / 1e6 for u, _ in records] == [10.0, 10.0, 10.5, 11.0, 12.5, 13.0]
    assert [p for _, p in records] == [a, a, b, b, a, b]


def test_radio_links_are_those_between_vehicles(tmp_path):
    path = tmp_path / "radio.json"
    path.write_text(json.dumps({"totals": {}, "links": [
        {"src": "1", "dst": "2", "sent": 10, "delivered": 9, "longest_gap_s": 0.5},
        {"src": "1", "dst": "monitor", "sent": 10, "delivered": 10, "longest_gap_s": 0.1},
        {"src": "127.0.0.1:5000", "dst": "2", "sent": 1, "delivered": 1,
         "longest_gap_s": 0.0}]}), encoding="utf-8")
    links = radio_links(path)
    assert [(x.src, x.dst, x.sent, x.delivered) for x in links] == [(1, 2, 10, 9)]
    assert radio_links(tmp_path / "missing.json") == []


def test_free_ports_are_distinct_bindable_and_outside_the_ephemeral_range():
    """The fleet's ports come from below Linux's ephemeral range, so no process's own socket
    is given one between the pick and the daemon's bind; one held by someone is skipped."""
    import random
    import socket

    from sitl.realtime.processes import LOOPBACK, PICK_RANGE, free_udp_ports

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as held:
        taken = random.Random(5).randrange(*PICK_RANGE)
        held.bind((LOOPBACK, taken))
        ports = free_udp_ports(12, random.Random(5))
    assert len(set(ports)) == 12 and taken not in ports
    assert all(PICK_RANGE[0] <= p < PICK_RANGE[1] < 32769 for p in ports)
    for p in ports:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.bind((LOOPBACK, p))
