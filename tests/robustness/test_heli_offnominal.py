"""The helicopter flown off its companion's trim (companion.uav.trim, companion.uav.flight):
lockstep runs of the heli alone on one 20 m leg of tests/robustness/heli-zigzag.yaml (~5 s of
CPU each). Measured before the collective trim and the timeouts (b36e4da's parent): 7 deg of
hover collective against the 5-degree trim sat on the pad in TAKEOFF for ever (the table gives
at most ~1.4 deg above the trim, the position integrator runs only airborne), 3 deg climbed away
to 232 m (the table cannot stop it and the integrator freezes while it moves), 10 deg sat on the
pad for ever."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from companion.uav.flight import FlightPhase
from sitl import metrics
from sitl.world import World, load_scenario

ZIGZAG = Path(__file__).resolve().parent / "heli-zigzag.yaml"
WAYPOINT = [20.0, 0.0, 10.0]


def _fly(alpha: dict, duration: float):
    patch = {"overrides": [{"role": "alpha", "set": alpha}],
             "vehicles.0.flight_plan.waypoints": [WAYPOINT]}
    world = World(load_scenario(ZIGZAG, patch))
    world.run(duration)
    return world, world.trace().vehicles[1]


def _closest(heli) -> float:
    pos = np.asarray(heli.position, dtype=float)
    ok = np.isfinite(pos).all(axis=1)
    return float(np.hypot(pos[ok, 0] - WAYPOINT[0], pos[ok, 1] - WAYPOINT[1]).min())


@pytest.mark.timeout(120)
@pytest.mark.parametrize("collective_deg", [7.0, 3.0])
def test_two_degrees_off_the_trim_flies_the_leg_and_lands(collective_deg):
    world, heli = _fly({"params.hover_collective_deg": collective_deg}, 130.0)
    assert world.units[1].node.core.phase is FlightPhase.DISARMED
    assert not world.units[1].sim.truth.crashed
    assert np.nanmax(np.asarray(heli.position, dtype=float)[:, 2]) < 13.0
    assert _closest(heli) <= 2.0
    assert metrics.landing_metrics(heli)["landed"]


@pytest.mark.timeout(120)
def test_a_heli_that_cannot_climb_lands_after_the_takeoff_timeout():
    """10 deg to hover: beyond the trim's 0.4 (2.8 deg) above the neutral; in ground effect it
    floats 0.17 m over its pad. The take-off gives up 60 s after its target reached 10 m
    (t = 80 s) and lands: spooling down there at minimum collective dropped it at 1.55 m/s, a
    crash."""
    world, heli = _fly({"params.hover_collective_deg": 10.0}, 95.0)
    assert world.units[1].node.core.phase is FlightPhase.DISARMED
    assert not world.units[1].sim.truth.crashed
    assert np.nanmax(np.asarray(heli.position, dtype=float)[:, 2]) < 0.3


@pytest.mark.timeout(120)
def test_the_landing_fallback_brings_a_floating_heli_down():
    """3.5 deg to hover and the trim's tracking off: the table and the position integrator hold
    it above its landing target; touchdown at 131.9 s without the fallback (land_timeout_s
    null), at 118.3 s with it (30 s after the target's bottom it sinks at 0.3 m/s)."""
    world, heli = _fly({"params.hover_collective_deg": 3.5, "collective_trim.rate_per_s": 0.0},
                       125.0)
    assert not world.units[1].sim.truth.crashed
    landing = metrics.landing_metrics(heli)
    assert landing["landed"] and landing["touchdown_time_s"] < 122.0
