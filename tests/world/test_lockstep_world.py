"""The lockstep world: deterministic for a seed, real MAVLink bytes on every link."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from sitl.world import World, load_scenario

ROOT = Path(__file__).resolve().parents[2]
FIELD = ROOT / "configs" / "scenarios" / "field-experiment.yaml"


def _run(seconds: float, seed: int) -> World:
    world = World(load_scenario(FIELD), seed=seed)
    world.run(seconds)
    return world


@pytest.fixture(scope="module")
def twice() -> tuple[World, World]:
    return _run(15.0, seed=3), _run(15.0, seed=3)


def test_same_seed_gives_identical_traces(twice: tuple[World, World]) -> None:
    a, b = (w.trace() for w in twice)
    assert set(a.vehicles) == set(b.vehicles) == {1, 2, 3, 4}
    for sysid, va in a.vehicles.items():
        vb = b.vehicles[sysid]
        np.testing.assert_array_equal(va.times, vb.times)
        np.testing.assert_array_equal(va.position, vb.position)
        np.testing.assert_array_equal(va.velocity, vb.velocity)
        for key, values in va.extra.items():
            np.testing.assert_array_equal(values, vb.extra[key])


def test_another_seed_gives_another_trace(twice: tuple[World, World]) -> None:
    other = _run(15.0, seed=4).trace()
    a = twice[0].trace()
    assert not np.array_equal(a.vehicles[2].position, other.vehicles[2].position)


def test_companions_drive_their_vehicles_over_mavlink(twice: tuple[World, World]) -> None:
    world = twice[0]
    for sysid in (2, 3, 4):
        unit = world.units[sysid]
        assert unit.sim.armed and unit.sim.mode_name == "MANUAL"
        assert unit.sim.stats["rc_accepted"] > 100
        counters = unit.node.counters()
        assert counters["vehicle_received"] > 100 and counters["link_received"] > 10
    uav = world.units[1]
    assert uav.sim.armed
    assert uav.sim.stats["rc_accepted"] > 500


def test_every_frame_is_tapped(tmp_path: Path) -> None:
    frames: list[tuple[float, bytes]] = []
    world = World(load_scenario(FIELD), tap=lambda t, b: frames.append((t, b)))
    world.run(2.0)
    assert len(frames) > 200
    assert all(b[0] == 0xFD for _, b in frames), "MAVLink 2 frames only"
    times = [t for t, _ in frames]
    assert times == sorted(times)
