"""Closed loop in lockstep, the UAV alpha's acceptance: SimVehicle running the Maxi Joker heli model
and its sensors, UavNode flying the tuned rule bases (paper section 3: four Sugeno controllers,
eq 17 pulses, CCPM, throttle ramps) over in-memory MAVLink links.

Criteria (all measured on the simulator's truth):

- take off to 10 m and hover 60 s in still air: horizontal RMS error <= 0.5 m, altitude RMS
  <= 0.3 m;
- the same hover in a 3 m/s wind with 2 m/s gusts (0.5 m/s vertical): horizontal RMS <= 1.5 m;
- fly the 30 m square of configs/fleet/uav-1.yaml, reaching each waypoint within 2 m;
- land within 1 m of the pad and spool down (rotor stopping, throttle idle, autopilot disarmed).

The hover errors are taken against the hover target the core flies to (home is the mean position
estimate on the pad). The GPS's slowly varying bias (0.8 m per axis, 60 s correlation) is off in
these flights: it is a navigation error the controller cannot see (it holds the estimate), so
with it the truth error is the bias; every other sensor error (GPS noise, IMU noise and bias,
compass, baro noise and drift) is on. A plot of throttle, rotor speed and position of the square
flight is written to the test's tmp_path, and to ``$UAV_FLIGHT_PLOT_DIR`` (relative to the repo,
e.g. ``out/uav-flight``) when that is set.
"""

from __future__ import annotations

import math
import os
from pathlib import Path

import matplotlib
import numpy as np
import pytest
from flight_helpers import REPO, Flight

from companion.uav.flight import FlightPhase

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

pytestmark = pytest.mark.scenario

HOVER_S = 60.0
ALTITUDE = 10.0
SQUARE = [(30.0, 0.0), (30.0, 30.0), (0.0, 30.0), (0.0, 0.0)]


def _errors(flight: Flight, start: int) -> tuple[float, float]:
    pos = np.array(flight.rec.pos[start:])
    target = np.array(flight.rec.target[start:])
    d = pos - target
    return (float(math.sqrt(np.mean(np.sum(d[:, :2] ** 2, axis=1)))),
            float(math.sqrt(np.mean(d[:, 2] ** 2))))


def _hover_flight(**kw) -> dict:
    f = Flight(plan={"waypoints": (), "takeoff_altitude_m": ALTITUDE, "land": False},
               gps_bias=False, **kw)
    assert f.run_until(lambda: f.phase() is FlightPhase.MISSION, 60.0)
    start = len(f.rec.t)
    f.run(HOVER_S)
    h_rms, z_rms = _errors(f, start)
    assert f.run_until(f.node.landed, 90.0, landing=True)
    end = f.now
    f.run(1.5, landing=True)
    released = f.node.release()
    f.run(0.5, landing=True)
    return {"flight": f, "h_rms": h_rms, "z_rms": z_rms, "landed_at": end, "released": released}


@pytest.fixture(scope="module")
def still():
    return _hover_flight()


@pytest.fixture(scope="module")
def windy():
    return _hover_flight(wind=(3.0, 0.0, 0.0), gusts=(2.0, 2.0, 0.5), seed=3)


@pytest.fixture(scope="module")
def square():
    f = Flight(gps_bias=False, seed=1)
    closest = [math.inf] * len(SQUARE)

    def track() -> bool:
        out = f.node.last_output
        if out is not None and out.waypoint_index is not None:
            p = f.model.truth.position
            x, y = SQUARE[out.waypoint_index]
            i = out.waypoint_index
            closest[i] = min(closest[i], math.hypot(p[0] - x, p[1] - y))
        return f.node.landed()

    landed = f.run_until(track, 300.0)
    f.run(1.0)
    return {"flight": f, "closest": closest, "landed": landed}


def test_hover_in_still_air(still):
    print(f"still air: horizontal RMS {still['h_rms']:.3f} m, altitude RMS {still['z_rms']:.3f} m")
    assert still["h_rms"] <= 0.5
    assert still["z_rms"] <= 0.3


def test_hover_in_wind_and_gusts(windy):
    print(f"3 m/s wind, 2 m/s gusts: horizontal RMS {windy['h_rms']:.3f} m")
    assert windy["h_rms"] <= 1.5


@pytest.mark.parametrize("case", ["still", "windy"])
def test_abort_lands_spools_down_and_releases(case, request):
    r = request.getfixturevalue(case)
    f = r["flight"]
    assert not f.model.crashed
    assert f.node.landed() and not f.vehicle.armed
    assert r["released"] and not f.node.release()
    assert not f.vehicle.rc.any_active(f.now, f.vehicle.override_timeout())


def test_square_reaches_every_waypoint(square):
    print("closest approach per waypoint (m):", [round(c, 2) for c in square["closest"]])
    assert square["landed"]
    assert all(c <= 2.0 for c in square["closest"])


def test_square_lands_on_the_pad_and_spools_down(square):
    f = square["flight"]
    rec = f.rec
    truth = f.model.truth
    miss = math.hypot(truth.position[0], truth.position[1])
    print(f"landing: {miss:.2f} m from the pad")
    assert not f.model.crashed and truth.on_ground
    assert miss <= 1.0
    assert f.node.phase is FlightPhase.DISARMED and not f.vehicle.armed
    phases = np.array([str(p) for p in rec.phase])
    down = np.flatnonzero(phases == FlightPhase.SPOOL_DOWN)
    assert down.size > 0
    thr = np.array(rec.throttle_us)[down]
    assert np.all(np.diff(thr) <= 1e-9) and thr[-1] == pytest.approx(1000.0, abs=20.0)
    rpm = np.array(rec.rpm)
    assert rpm[-1] < 0.9 * rpm[down[0]]
    assert min(rec.throttle_us) >= 1000.0 and max(rec.throttle_us) <= 1900.0


def _plot(flight: Flight, path: Path) -> None:
    a = flight.rec.arrays()
    t, pos = a["t"], a["pos"]
    fig, ax = plt.subplots(4, 1, figsize=(10, 11), sharex=False)
    ax[0].plot(t, a["throttle_us"], color="tab:red")
    ax[0].set_ylabel("throttle (us)")
    ax[1].plot(t, a["rpm"], color="tab:purple")
    ax[1].set_ylabel("rotor speed (rpm)")
    for i, name in enumerate("xyz"):
        ax[2].plot(t, pos[:, i], label=name)
    ax[2].set_ylabel("position ENU (m)")
    ax[2].set_xlabel("time (s)")
    ax[2].legend(loc="upper left")
    ax[3].plot(pos[:, 0], pos[:, 1], color="tab:blue", label="flown (truth)")
    ax[3].plot([0, *[p[0] for p in SQUARE]], [0, *[p[1] for p in SQUARE]], "k--", lw=0.8,
               label="waypoints")
    ax[3].set_aspect("equal")
    ax[3].set_xlabel("east (m)")
    ax[3].set_ylabel("north (m)")
    ax[3].legend(loc="upper right")
    fig.suptitle("UAV flight: spool-up, take-off to 10 m, 30 m square, landing, spool-down")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)
    plt.close(fig)


def test_flight_plot_is_written(square, tmp_path):
    paths = [tmp_path / "uav-flight.png"]
    out = os.environ.get("UAV_FLIGHT_PLOT_DIR")
    if out:
        base = Path(out)
        paths.append((base if base.is_absolute() else REPO / base) / "uav-flight.png")
    for path in paths:
        _plot(square["flight"], path)
        assert path.stat().st_size > 10_000
