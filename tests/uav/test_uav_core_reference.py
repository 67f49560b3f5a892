"""UavCore against recorded outputs of the numpy implementation it replaced (the plain-float one-
command path of the fuzzy engine, hover controller, CCPM and eq 17 must not change what is flown).

``data/core_reference.json`` holds every 25th step of :func:`trajectory` as computed by the
numpy implementation (arrays through the engine, the controller and the mixing): phase, waypoint
index, hover target, the four commands, the three swash servos, the throttle and the pulses. The
trajectory is closed over the target (the state moves toward it with noise), crosses every flight
phase, two estimator losses (BLIND_LAND) and inputs beyond the rule bases' ranges. Regenerate only
for an intended change of behaviour, from tests/uav::

    python test_uav_core_reference.py > data/core_reference.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

import numpy as np
import pytest
from uav_helpers import make_core

from companion.state import VehicleState
from companion.uav.flight import FlightPhase, Waypoint

DATA = Path(__file__).resolve().parent / "data" / "core_reference.json"
STEPS = 9000
EVERY = 25
PLAN = [Waypoint(20.0, 0.0, 10.0), Waypoint(20.0, 25.0, 12.0, hold_s=1.0, heading=1.2),
        Waypoint(-5.0, 10.0, 8.0, hold_s=0.5)]


def _digits(values) -> list[float]:
    """12 significant digits (a compact file; far below the 1e-9 tolerance)."""
    return [float(f"{float(v):.12g}") for v in values]


def trajectory(steps: int = STEPS, every: int = EVERY) -> list[list]:
    """Every ``every``-th step's outputs along the reference flight (module docstring)."""
    core = make_core(cruise_speed_mps=2.0, hold_s=2.0, takeoff_altitude_m=8.0)
    rng = np.random.default_rng(20261214)
    dt = 0.02
    core.arm(0.0)
    core.start(0.0, PLAN)
    pos, vel, heading = np.zeros(3), np.zeros(3), 0.0
    records = []
    for k in range(steps):
        now = k * dt
        valid = not (1900 < k < 1960 or 7000 < k < 7300)
        state = VehicleState(time=now, position=pos + rng.normal(0.0, (0.3, 0.3, 0.05)),
                             velocity=vel + rng.normal(0.0, (0.3, 0.3, 0.05)),
                             acceleration=rng.normal(0.0, 3.0, 3),
                             heading=heading + rng.normal(0.0, 0.3), roll=rng.normal(0.0, 0.3),
                             pitch=rng.normal(0.0, 0.3), armed=True, mode="STABILIZE",
                             valid=valid)
        out = core.step(now, state)
        if k % every == 0:
            t, c = out.target, out.command
            records.append([k, str(out.phase), out.waypoint_index,
                            None if t is None else _digits([t.x, t.y, t.z, t.heading]),
                            _digits([c.roll, c.pitch, c.collective, c.yaw]), _digits(out.servos),
                            _digits([out.throttle_us])[0], sorted(out.pulses.items())])
        if out.target is not None and out.phase is not FlightPhase.SPOOL_UP:
            goal = out.target.position + rng.normal(0.0, (2.0, 2.0, 0.0))
            new = pos + np.clip(goal - pos, -3.0 * dt, 3.0 * dt)
            vel, pos, heading = (new - pos) / dt, new, out.target.heading
        if out.phase is FlightPhase.DISARMED and k > 0:
            core.arm(now)
            core.start(now, PLAN)
    return records


@pytest.fixture(scope="module")
def recorded():
    return json.loads(DATA.read_text())


def test_outputs_equal_the_numpy_implementation(recorded):
    got = trajectory()
    assert len(got) == len(recorded)
    phases = {r[1] for r in recorded}
    assert {p.value for p in FlightPhase} - phases <= {"armed", "disarmed"}   # instantaneous here
    for new, old in zip(got, recorded, strict=True):
        assert new[:3] == old[:3]
        assert (new[3] is None) == (old[3] is None)
        if old[3] is not None:
            np.testing.assert_allclose(new[3], old[3], rtol=0, atol=1e-9)
        np.testing.assert_allclose(new[4] + new[5] + [new[6]], old[4] + old[5] + [old[6]],
                                   rtol=0, atol=1e-9)
        assert [list(p) for p in new[7]] == old[7]


if __name__ == "__main__":
    json.dump(trajectory(), sys.stdout, separators=(",", ":"))
    sys.stdout.write("\n")
