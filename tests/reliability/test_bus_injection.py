"""Forged leader messages into a running real-time fleet: every one is dropped.

Real processes on loopback: ``sitl radio``, ``sitl vehicle --model rover`` and ``companion ugv``
(UGV 2 with configs/fleet/ugv-2.yaml, its ports rewritten); the leader is the test, signing with
the fleet key (tests/reliability/reliability_rt.py). Once the truck has settled in the band
around the genuine leader, an attacker sends straight to the daemon's bus port, claiming to be
the leader 50 m east: unsigned frames, frames signed with a wrong key, and replays of genuine
frames (ones the daemon took earlier, and genuinely signed ones placing the leader 50 m east
captured before newer ones went out). The truck must not move (its broadcast position stays put)
and the daemon's counters must show every forged frame dropped under its own kind. Then the
genuine leader really moves 12 m: the truck follows, which shows the check above could fail.

A second run restarts the daemon while the leader is silent and replays, to the new process,
genuinely signed frames recorded before the restart: a receiver keeps the streams it
has seen in memory only, and MAVLink's 60 s window for a new stream let the recording in (the
truck drove 8.6 m toward it); they must now count as replays.
"""

from __future__ import annotations

import signal
import time
from pathlib import Path

import numpy as np
import pytest
from reliability_rt import (
    Leader,
    counters_events,
    exit_statuses,
    following,
    forged_frames,
    latest_position,
    positions_between,
    ugv_fleet,
    wait_until,
    wrong_key,
)

from sitl.realtime import ManagedProcess

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(180)]

FAKE = (50.0, 0.0)
PER_KIND = 300
ATTACK_S = 10.0
#: the truck's broadcast position is its autopilot's estimate (an RTK receiver here: centimetres)
#: which the truck's own band keeping moves: a settled truck may appear to drift by this much;
#: one following the forged leader would cover 10 m and more in the attack's 10 s
STILL_M = 2.0


def _send_spread(leader: Leader, port: int, frames: list[bytes], seconds: float) -> None:
    """Send ``frames`` to ``127.0.0.1:port`` evenly over ``seconds``, the leader broadcasting."""
    start = time.monotonic()
    for k, data in enumerate(frames):
        leader.sock.sendto(data, ("127.0.0.1", port))
        due = start + seconds * (k + 1) / len(frames)
        while time.monotonic() < due:
            leader.step()
            time.sleep(0.005)


def test_forged_leader_is_ignored_and_counted(tmp_path: Path) -> None:
    # The leader (the test) broadcasts its exact position: an RTK truck, whose error is not the
    # metres of slow error a standard receiver shares with a real leader's (sitl.gnss), settles
    # where it thinks it is within the test's 12 s.
    with ugv_fleet(tmp_path, (2,), gps_class="rtk") as fleet:
        with following(fleet) as leader:
            ugv = fleet.member(2)
            leader.run(1.0)
            captured = list(leader.capture)
            assert wait_until(lambda: latest_position(fleet, 2) is not None, 10.0, leader)
            leader.run(12.0)
            settled_from = fleet.monitor.now()
            leader.run(3.0)
            before = positions_between(fleet, 2, settled_from, fleet.monitor.now())
            assert len(before) > 10
            assert np.ptp(before, axis=0).max() < STILL_M, "the truck has not settled"
            home = before.mean(axis=0)

            stale = leader.frames_at(FAKE, PER_KIND // 2)
            leader.run(1.0)
            replays = (stale + captured * (PER_KIND // len(captured) + 1))[:PER_KIND]
            unsigned = forged_frames(leader, FAKE, PER_KIND, key=None)
            bad = forged_frames(leader, FAKE, PER_KIND, key=wrong_key())
            attack = [f for triple in zip(unsigned, bad, replays, strict=True) for f in triple]
            attack_from = fleet.monitor.now()
            _send_spread(leader, ugv.bus_port, attack, ATTACK_S)
            leader.run(2.0)
            during = positions_between(fleet, 2, attack_from, fleet.monitor.now())
            assert len(during) > 50
            drift = np.hypot(*(during - home).T)
            assert drift.max() < STILL_M, f"the truck moved {drift.max():.2f} m under attack"
            to_fake = np.hypot(*(during - np.asarray(FAKE)).T)
            closing = np.hypot(*(home - np.asarray(FAKE))) - to_fake.min()
            print(f"injection: drift {drift.max():.2f} m, closing on the fake {closing:.2f} m")
            assert closing < STILL_M, f"the truck closed in on the forged leader by {closing:.2f} m"

            leader.position[0] += 12.0
            moved_from = fleet.monitor.now()
            leader.run(12.0)
            after = positions_between(fleet, 2, moved_from, fleet.monitor.now())
            assert np.hypot(*(after[-1] - home)) > 5.0, "the truck did not follow the leader"
        assert exit_statuses(fleet) == {2: 0}
        final = counters_events(fleet, ugv)[-1]
        assert final["link_unsigned"] == PER_KIND, final
        assert final["link_bad_signature"] == PER_KIND, final
        assert final["link_replay"] == PER_KIND, final
        assert final["link_unsigned_accepted"] == 0
        assert final["peers_reboots"] == 0


def test_frames_recorded_before_a_restart_are_replays_to_the_new_process(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    state = tmp_path / "state"
    state.mkdir()
    monkeypatch.setenv("STATE_DIRECTORY", str(state))
    with ugv_fleet(tmp_path / "run", (2,), gps_class="rtk") as fleet:
        with following(fleet) as leader:
            ugv = fleet.member(2)
            assert ugv.daemon is not None
            assert wait_until(lambda: latest_position(fleet, 2) is not None, 10.0, leader)
            leader.run(8.0)
            recorded = leader.frames_at(FAKE, PER_KIND)   # genuine signatures, 50 m east
            leader.run(2.0)
            # the leader falls silent; the daemon restarts (SIGTERM: its truck left stopped)
            ugv.daemon.signal(signal.SIGTERM)
            assert ugv.daemon.wait(10.0) == 0
            time.sleep(1.0)
            restart = ManagedProcess("companion-ugv-2-restart", ugv.daemon.argv, fleet.workdir,
                                     ugv.notify.env())
            fleet.processes.append(restart)
            ugv.daemon = restart
            assert wait_until(lambda: len(ugv.notify.lines("READY=1")) >= 2, 15.0)
            time.sleep(1.0)
            home = latest_position(fleet, 2)
            assert home is not None
            attack_from = fleet.monitor.now()
            start = time.monotonic()
            for k, data in enumerate(recorded):
                leader.sock.sendto(data, ("127.0.0.1", ugv.bus_port))
                time.sleep(max(0.0, start + ATTACK_S * (k + 1) / len(recorded)
                               - time.monotonic()))
            time.sleep(1.0)
            during = positions_between(fleet, 2, attack_from, fleet.monitor.now())
        assert exit_statuses(fleet) == {2: 0}
        assert len(during) > 50
        drift = np.hypot(*(during - home).T)
        assert drift.max() < STILL_M, f"the restarted truck moved {drift.max():.2f} m"
        final = counters_events(fleet, ugv)[-1]
        assert final["link_replay"] == PER_KIND, final
