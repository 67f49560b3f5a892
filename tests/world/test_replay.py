"""sitl.replay: the simulated stack driven by a recording of the companions' bytes flies exactly
the recorded flight (the same true states, the same frames on every link, the same radio
counters), and refuses a recording that does not fit the world."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.replay import ReplayedNode, record_traffic, replay
from sitl.world import World, load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "field-experiment.yaml"
SECONDS = 18.0


def _world(frames: list[tuple[float, bytes]]) -> World:
    return World(load_scenario(SCENARIO), tap=lambda t, d: frames.append((t, bytes(d))))


@pytest.fixture(scope="module")
def recorded():
    frames: list[tuple[float, bytes]] = []
    world = _world(frames)
    traffic = record_traffic(world, SECONDS)
    return world, traffic, frames


def test_replay_flies_the_recorded_flight(recorded):
    original, traffic, frames = recorded
    # record_traffic gave the world its own nodes back.
    assert not any(isinstance(u.node, ReplayedNode) for u in original.units.values())
    again: list[tuple[float, bytes]] = []
    world = _world(again)
    replay(world, traffic)
    world.run(SECONDS)
    a, b = original.trace(), world.trace()
    for sysid, va in a.vehicles.items():
        vb = b.vehicles[sysid]
        assert np.array_equal(va.times, vb.times)
        assert np.array_equal(va.position, vb.position), sysid
        assert np.array_equal(va.velocity, vb.velocity), sysid
        for key in va.extra:
            assert np.array_equal(va.extra[key], vb.extra[key], equal_nan=True), (sysid, key)
    # The heli spooled up and lifted off (at ~14 s) within the window: a real flight replayed.
    heli = a.vehicles[1]
    assert heli.position[-1, 2] > heli.position[0, 2] + 0.5
    assert len(again) == len(frames) and again == frames
    assert world.radio.totals() == original.radio.totals()
    # The replayed nodes read nothing: what reached them was discarded.
    assert all(u.node.discarded > 0 for u in world.units.values())


def test_replay_refuses_what_does_not_fit(recorded):
    _, traffic, _ = recorded
    world = World(load_scenario(SCENARIO))
    with pytest.raises(ValueError, match="recording has vehicles"):
        replay(world, {k: v for k, v in traffic.items() if k != 1})
    replay(world, {k: v[:3] for k, v in traffic.items()})
    with pytest.raises(RuntimeError, match="recording ends after 3 steps"):
        world.run(1.0)
