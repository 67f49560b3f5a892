"""Closed loop: three UgvCores drive kinematic bicycles around a static or moving centre.

Table 1 formation (docs/equations.md); the bicycles have the E-Maxx's wheelbase, a 0.5 s speed
lag and a 300 deg/s steering slew. After convergence every truck stays in the band
(``R* - dR_in <= r <= R* + dR_out``, eq 5) and no two trucks come closer than ``dR_avoid``.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from ugv_helpers import Bicycle, peer

from companion.formation import FormationParams, weighted_radius
from companion.ugv.core import FormationTarget, UgvCore, UgvCoreParams, UgvState

T1 = FormationParams.table1()
LEADER = 1
STARTS = ((-15.0, -12.0, 0.5), (1.0, 1.0, 2.0), (18.0, 6.0, -2.5))


def simulate(speed: float, broadcast: bool, duration: float = 120.0, dt: float = 0.1):
    cores = {11 + i: UgvCore(UgvCoreParams(sysid=11 + i, leader_sysid=LEADER)) for i in range(3)}
    trucks = {
        11 + i: Bicycle(x, y, h, speed_tau=0.5, steer_rate=math.radians(300.0))
        for i, (x, y, h) in enumerate(STARTS)
    }
    times, radii, gaps, states = [], [], [], []
    t = 0.0
    for _ in range(int(round(duration / dt))):
        center = np.array([speed * t, 0.0])
        peers = {LEADER: peer(LEADER, center[0], center[1], t, v=(speed, 0.0), heading=0.0)}
        peers.update({sid: tr.as_peer(sid, t) for sid, tr in trucks.items()})
        formation = (
            FormationTarget(center, 0.0, T1, "rear", (speed, 0.0), LEADER, 0, t)
            if broadcast
            else None
        )
        outs = {
            sid: core.step(t, trucks[sid].state(t), peers, formation) for sid, core in cores.items()
        }
        for sid, tr in trucks.items():
            tr.step(outs[sid].command, dt)
        t += dt
        pts = np.array([tr.xy for tr in trucks.values()])
        times.append(t)
        radii.append(weighted_radius(pts, np.array([speed * t, 0.0]), 0.0, T1))
        gaps.append(min(np.hypot(*(pts[i] - pts[j])) for i in range(3) for j in range(i + 1, 3)))
        states.append({o.state for o in outs.values()})
    return np.array(times), np.array(radii), np.array(gaps), states


@pytest.mark.parametrize(
    ("speed", "broadcast"),
    [(0.0, False), (1.0, False), (1.0, True)],
    ids=["static", "moving-leader-position", "moving-broadcast-formation"],
)
def test_three_trucks_converge_into_band_and_keep_apart(speed, broadcast):
    times, radii, gaps, states = simulate(speed, broadcast)
    converged = times >= 60.0
    lo, hi = T1.r_star - T1.dr_in, T1.r_star + T1.dr_out
    in_band = np.all((radii >= lo) & (radii <= hi), axis=1)
    assert in_band[converged].all(), f"out of band at t={times[converged][~in_band[converged]][:3]}"
    assert gaps[times >= 20.0].min() >= T1.dr_avoid
    assert not any(s.holding for step in states for s in step)
    if speed == 0.0:
        assert states[-1] == {UgvState.SETTLED}  # parked in the band, not hunting
    else:
        assert UgvState.SETTLED not in states[-1]
