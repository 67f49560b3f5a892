"""A UGV daemon killed with SIGKILL and restarted as systemd would: the fleet stays safe.

Real processes as in test_bus_injection.py, three UGV betas (2, 3, 4) around the test's leader,
``$STATE_DIRECTORY`` set as under systemd (signing timestamps persist there). Once the trucks have
settled, the daemons of UGV 3 and UGV 4 get SIGKILL (no safe exit). UGV 4 stays dead (systemd
out of restarts): its vehicle must come to rest on its own once its RC overrides time out
(RC_OVERRIDE_TIME, 3 s, on the simulated autopilot; checked 1 s later). UGV 3 is restarted after
``RestartSec=2s``: the same command with the same environment. Within 10 s of the restart the
daemon is READY again, its signed broadcasts are taken by the bus monitor (no replay: the
persisted reservation put its timestamps past every one used before the kill), its RC overrides
reach the vehicle again and the truck is in the band; no two trucks ever closer than 0.9
dR_avoid. The restarted daemon knows of UGV 4, silent since before it started, from the
neighbours it kept in ``$STATE_DIRECTORY`` (companion/nodes/peer_memory.py): without that it drove
to within 2.1 m of the standing truck 4 in one run.
"""

from __future__ import annotations

import json
import os
import signal
import time
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from reliability_rt import (
    Leader,
    following,
    latest_position,
    positions_between,
    ugv_fleet,
    wait_until,
)

from companion.formation import weighted_radius
from sitl.realtime import ManagedProcess

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]

RESTART_SEC = 2.0
REJOIN_S = 10.0
#: RC_OVERRIDE_TIME of the simulated autopilot (sitl/autopilot/params.py), s
OVERRIDE_TIMEOUT_S = 3.0


def _in_band(p: np.ndarray, leader: Leader) -> bool:
    f = leader.formation
    r = float(weighted_radius(p[:2], leader.position[:2], 0.0, f))
    return f.r_star - f.dr_in <= r <= f.r_star + f.dr_out


def _track(fleet: Any, sysid: int) -> tuple[np.ndarray, np.ndarray]:
    """(times, (K, 2) positions) the monitor received from ``sysid``."""
    with fleet.monitor.lock:
        log = fleet.monitor.positions[sysid]
        return np.asarray(log.times), np.asarray([p[:2] for p in log.position])


def test_sigkill_and_restart_rejoins(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    state = tmp_path / "state"
    state.mkdir()
    monkeypatch.setenv("STATE_DIRECTORY", str(state))
    with ugv_fleet(tmp_path / "run", (2, 3, 4)) as fleet:
        with following(fleet) as leader:
            victim = fleet.member(3)
            assert victim.daemon is not None
            assert wait_until(lambda: all(latest_position(fleet, s) is not None
                                          for s in (2, 3, 4)), 10.0, leader)
            leader.run(15.0)
            ts_file = state / "signing-3.ts"
            assert ts_file.exists()

            orphan = fleet.member(4)
            assert orphan.daemon is not None
            os.kill(victim.daemon.pid, signal.SIGKILL)
            os.kill(orphan.daemon.pid, signal.SIGKILL)
            killed = time.monotonic()
            killed_at = fleet.monitor.now()
            assert victim.daemon.wait(5.0) == -signal.SIGKILL
            assert orphan.daemon.wait(5.0) == -signal.SIGKILL
            reserved = int(ts_file.read_text())
            remembered = json.loads((state / "peers-3.json").read_text())
            assert 4 in [row[0] for row in remembered["peers"]], remembered
            leader.run(RESTART_SEC)

            argv = victim.daemon.argv
            restart = ManagedProcess("companion-ugv-3-restart", argv, fleet.workdir,
                                     victim.notify.env())
            fleet.processes.append(restart)
            restarted_at = fleet.monitor.now()
            t0 = time.monotonic()
            assert wait_until(lambda: len(victim.notify.lines("READY=1")) >= 2, REJOIN_S, leader)
            ready_s = time.monotonic() - t0

            def back() -> bool:
                return len(positions_between(fleet, 3, restarted_at, fleet.monitor.now())) > 0

            assert wait_until(back, REJOIN_S - ready_s, leader), restart.stderr()[-2000:]
            rejoin_s = time.monotonic() - t0
            leader.run(max(0.0, killed + OVERRIDE_TIMEOUT_S + 1.0 - time.monotonic()))
            gap = fleet.probe(orphan, timeout=3.0)
            leader.run(max(0.0, REJOIN_S - rejoin_s))
            snap = fleet.probe(victim, timeout=3.0)
            p3 = latest_position(fleet, 3)
            assert p3 is not None
            since = positions_between(fleet, 3, restarted_at, restarted_at + REJOIN_S + 1.0)
            in_band = any(_in_band(p, leader) for p in since)
            counters = fleet.monitor.counters()
            tracks = {s: _track(fleet, s) for s in (2, 3, 4)}
        print(f"restart: killed at {killed_at:.1f} s, READY after {ready_s:.2f} s, on the bus "
              f"after {rejoin_s:.2f} s; speed in the gap {gap.ground_speed_mps:.2f} m/s")
        assert rejoin_s <= REJOIN_S
        assert gap.heartbeat and gap.ground_speed_mps is not None
        assert gap.ground_speed_mps < 0.3, gap.as_dict()
        assert snap.overrides, "no RC overrides reach the vehicle after the restart"
        assert in_band, (p3, since[-5:])
        assert counters["link_replay"] == 0 and counters["link_bad_signature"] == 0, counters
        assert int(ts_file.read_text()) > reserved
        dr_avoid = leader.formation.dr_avoid
        pairs = {}
        for a, b in ((2, 3), (2, 4), (3, 4)):
            (ta, pa), (tb, pb) = tracks[a], tracks[b]
            k = np.clip(np.searchsorted(tb, ta), 0, len(tb) - 1)
            d = np.hypot(*(pa - pb[k]).T)
            pairs[(a, b)] = (round(float(d.min()), 2), round(float(ta[int(d.argmin())]), 1))
        closest = min(v[0] for v in pairs.values())
        assert closest >= 0.9 * dr_avoid, (pairs, "killed at", round(killed_at, 1),
                                           "restarted at", round(restarted_at, 1))
