"""GPS lost for good at 10 m (docs/failsafes.md, "UAV estimator invalid in the air"), in
lockstep: the Maxi Joker heli model and UavNode, the GPS reporting no fix from the loss
on (``sitl.sensors.GPS.inject_loss``, the ``gps_loss`` fault). The companion's state turns
invalid, the core lands blind (hover attitude held, collective below the trim, timed descent)
and spools down; the node disarms the autopilot. Measured on the simulator's truth: no crash,
touchdown sink below the model's hard-landing limit, drift from the loss point, time to land.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from flight_helpers import Flight

from companion.uav.flight import FlightPhase

pytestmark = pytest.mark.scenario

#: measured drift in still air is 11-18 m (the blind descent holds the hover attitude, nothing
#: holds the position: docs/failsafes.md); this bound catches a fly-away, not a precise landing
MAX_DRIFT_M = 25.0


def test_gps_lost_in_hover_lands_blind_without_crashing():
    f = Flight(plan={"waypoints": (), "takeoff_altitude_m": 10.0, "land": False}, gps_bias=False)
    assert f.run_until(lambda: f.phase() is FlightPhase.MISSION, 60.0)
    f.run(10.0)
    loss_at, p0 = f.now, np.array(f.model.truth.position, dtype=float)
    f.vehicle.sensors["gps"].inject_loss(math.inf, start=loss_at)
    sink: list[tuple[float, float, bool]] = []
    f.before_node.append(lambda now: sink.append(
        (now, -float(f.model.truth.velocity[2]), bool(f.model.truth.on_ground))))
    done = f.run_until(lambda: f.phase() is FlightPhase.DISARMED and not f.vehicle.armed, 60.0)
    truth = f.model.truth
    assert done, f"phase {f.phase()} armed {f.vehicle.armed}"
    assert not truth.crashed, f.model.crash_reason
    assert FlightPhase.BLIND_LAND in f.rec.phase
    assert not f.node.own.valid
    first = next(i for i, (_, _, g) in enumerate(sink) if g)
    touchdown_t, touchdown_sink = sink[first][0] - loss_at, sink[first - 1][1]
    limit = f.model.params.crash_vertical_speed_mps
    drift = float(np.hypot(*(np.array(truth.position)[:2] - p0[:2])))
    print(f"touchdown {touchdown_t:.1f} s after the loss at {touchdown_sink:.2f} m/s "
          f"(limit {limit}), drift {drift:.1f} m, disarmed {f.now - loss_at:.1f} s after")
    assert touchdown_sink < limit
    assert touchdown_sink < 1.2
    assert drift < MAX_DRIFT_M
    assert f.rec.throttle_us[-1] == f.node.core.airframe.throttle.idle_us
