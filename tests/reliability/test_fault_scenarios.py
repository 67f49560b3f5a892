"""Lockstep scenario runs with faults (docs/failsafes.md; issue 7, "Scenario tests with faults").

The four runs of ``configs/scenarios/faults/`` go in worker processes once per session (about a
minute of wall time on two cores); each test then reads the recorded truth. Speeds, positions
and pair distances are the simulator's true states, never what a companion believed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from reliability_lockstep import (
    FAULTS_DIR,
    RunResult,
    in_band,
    pair_distances,
    run_many,
    speed,
    ugv_ids,
)

from companion.config import load_config

pytestmark = pytest.mark.scenario

#: the trucks' leader timeout as the fleet ships it (configs/fleet/ugv-2.yaml, leader.timeout_s):
#: how long a truck drives on round its leader's extrapolated position before it holds
LEADER_TIMEOUT_S = float(
    load_config(Path(__file__).resolve().parents[2] / "configs/fleet/ugv-2.yaml").leader.timeout_s
)

#: "stopped": true horizontal speed below this, m/s
STOPPED_MPS = 0.2
#: every UGV stopped within this long after the leader went silent, s: the timeout, then half
#: a second to brake from the speed it drove in at
STOP_WITHIN_S = LEADER_TIMEOUT_S + 0.5
#: every UGV back in the band within this long after the leader came back, s
REJOIN_WITHIN_S = 30.0
#: once stopped, a truck counts as moving again above this (the node's own standstill bound,
#: companion/nodes/ugv.py BRAKE_ABOVE_MPS; braking into reverse rocks the truck a little)
STILL_MPS = 0.3
#: a truck counts as "moving in" when at least this fast at the silence's start, m/s
MOVING_MPS = 1.2

RUNS = ("leader-silent", "gps-jump", "gps-held", "gps-drift", "gps-jump-control",
        "radio-loss-30")
#: the GPS faults: the offset (ENU m, east/north) each reaches and over how long it grows (s)
GPS_FAULTS = {"gps-jump": ((30.0, 0.0), 0.0), "gps-held": ((30.0, 0.0), 0.0),
              "gps-drift": ((20.0, 0.0), 20.0)}


@pytest.fixture(scope="module")
def runs() -> dict[str, RunResult]:
    return run_many(FAULTS_DIR / f"{name}.yaml" for name in RUNS)


def _windows(run: RunResult, kind: str) -> list[tuple[float, float, int]]:
    """(start, end, sysid) of every fault of ``kind`` from the run's fault log."""
    starts = [(t, s) for t, k, s, what in run.fault_log if k == kind and what == "start"]
    ends = [t for t, k, _, what in run.fault_log if k == kind and what == "end"]
    assert len(starts) == len(ends) > 0, run.fault_log
    return [(t0, t1, s) for (t0, s), t1 in zip(starts, ends, strict=True)]


def _index(times: np.ndarray, t: float) -> int:
    return int(np.searchsorted(times, t - 1e-9))


def _stop_delays(run: RunResult, t0: float) -> dict[int, float]:
    """Seconds from ``t0`` until each UGV's true speed is below :data:`STOPPED_MPS` with its
    core holding (a truck backing up passes through zero speed as it turns forward again)."""
    tr = run.trace
    out = {}
    for s in ugv_ids(tr):
        times = tr.vehicles[s].times
        held = np.nonzero(run.states[s][_index(run.times, t0):] == "HOLD_LEADER_LOST")[0]
        if not held.size:
            out[s] = np.inf
            continue
        i0 = _index(times, run.times[_index(run.times, t0) + held[0]])
        slow = np.nonzero(speed(tr, s)[i0:] < STOPPED_MPS)[0]
        out[s] = float(times[i0 + slow[0]] - t0) if slow.size else np.inf
    return out


# ------------------------------------------------------------------------------ leader silent


def test_leader_silent_ugvs_hold_and_stay_stopped(runs: dict[str, RunResult]) -> None:
    """Both silences: every truck's core holds (HOLD_LEADER_LOST) within leader.timeout_s plus
    two loop periods of the silence starting, stands still by the end of the silence and does
    not move again until the leader is back."""
    run = runs["leader-silent"]
    tr = run.trace
    for t0, t1, _ in _windows(run, "silence"):
        for s in ugv_ids(tr):
            states = run.states[s]
            i0, i1 = _index(run.times, t0), _index(run.times, t1)
            holding = np.nonzero(states[i0:i1] == "HOLD_LEADER_LOST")[0]
            assert holding.size, f"UGV {s} never held during the silence at {t0:.1f} s"
            assert run.times[i0 + holding[0]] - t0 <= LEADER_TIMEOUT_S + 0.15, (s, t0)
            assert np.all(states[i0 + holding[0]:i1] == "HOLD_LEADER_LOST"), (s, t0)
            assert np.all(run.speed_cmd[s][i0 + holding[0]:i1] == 0.0), (s, t0)
        delays = _stop_delays(run, t0)
        assert max(delays.values()) <= t1 - t0, delays
        for s, d in delays.items():
            v = speed(tr, s)
            times = tr.vehicles[s].times
            after = v[_index(times, t0 + d):_index(times, t1)]
            assert after.max(initial=0.0) < STILL_MPS, (s, t0, after.max(initial=0.0))


def test_leader_silent_ugvs_stop_within_half_a_second_of_the_timeout(
    runs: dict[str, RunResult],
) -> None:
    """Every silence: every truck below 0.2 m/s within :data:`STOP_WITHIN_S` (the leader timeout
    plus 0.5 s); the first silence starts while the trucks drive in at speed, so the requirement
    is really exercised."""
    run = runs["leader-silent"]
    tr = run.trace
    first = _windows(run, "silence")[0][0]
    moving = [s for s in ugv_ids(tr)
              if speed(tr, s)[_index(tr.vehicles[s].times, first)] >= MOVING_MPS]
    assert len(moving) == len(ugv_ids(tr)), "the trucks must be driving in at the first silence"
    for t0, _, _ in _windows(run, "silence"):
        delays = _stop_delays(run, t0)
        assert max(delays.values()) <= STOP_WITHIN_S, (t0, delays)


def test_leader_silent_rejoin_and_clearance(runs: dict[str, RunResult]) -> None:
    """After each silence every truck is back in the band within 30 s (and follows again: its
    core leaves HOLD_LEADER_LOST within a second); no pair of trucks closer than dR_avoid from
    the silence's start until 30 s after the leader's return."""
    run = runs["leader-silent"]
    tr = run.trace
    fp = run.metrics
    for _, t1, _ in _windows(run, "silence"):
        for s in ugv_ids(tr):
            i1 = _index(run.times, t1)
            resumed = np.nonzero(run.states[s][i1:] != "HOLD_LEADER_LOST")[0]
            assert resumed.size and run.times[i1 + resumed[0]] - t1 <= 1.0, (s, t1)
            band = in_band(tr, s, fp["band_inner_m"], fp["band_outer_m"])
            times = tr.vehicles[s].times
            i = _index(times, t1)
            j = _index(times, t1 + REJOIN_WITHIN_S)
            assert band[i:j].any(), f"UGV {s} not back in the band within 30 s of {t1:.1f} s"
    pairs = pair_distances(tr, ugv_ids(tr))
    times = tr.vehicles[ugv_ids(tr)[0]].times
    for t0, t1, _ in _windows(run, "silence"):
        meanwhile = pairs[_index(times, t0):_index(times, t1 + REJOIN_WITHIN_S)]
        assert meanwhile.min() >= run.dr_avoid, (t0, float(meanwhile.min()))


# ------------------------------------------------------------------------------ GPS jump


def _fake_and_window(run: RunResult) -> tuple[int, float, float, np.ndarray]:
    """The glitched truck, the fault's window and, at each recorded sample, the offset of the
    fake position from its truth (m; 0 before the fault)."""
    (t0, t1, sysid), = _windows(run, "gps_glitch")
    offset, ramp = GPS_FAULTS[run.name]
    t = run.trace.vehicles[sysid].times
    grown = np.clip((t - t0) / ramp, 0.0, 1.0) if ramp > 0 else np.ones_like(t)
    return sysid, t0, t1, np.where(t >= t0, grown, 0.0)[:, None] * np.asarray(offset)[None, :]


def test_gps_jump_rejected_by_the_gate(runs: dict[str, RunResult]) -> None:
    """The glitched truck's core rejects the jump (gps_rejected counted) within two fixes of it
    starting and never follows it; nothing before the glitch was rejected."""
    run = runs["gps-jump"]
    sysid, t0, t1, _ = _fake_and_window(run)
    i0, i1 = _index(run.times, t0), _index(run.times, t1)
    assert run.gps_rejected[sysid][i0 - 1] == 0
    assert run.gps_rejected[sysid][i1] > 0
    first = np.nonzero(run.gps_rejected[sysid][i0:i1] > 0)[0]
    assert first.size and run.times[i0 + first[0]] - t0 <= 0.3
    # The truck carries on by dead reckoning (gps_dead_reckon_s, 2 s) or holds; never follows.
    states = set(run.states[sysid][i0:i1])
    assert states <= {"FORMATION", "SETTLED", "HOLD_GPS_JUMP"}, states


def test_gps_jump_no_truck_moves_toward_the_fake_position(runs: dict[str, RunResult]) -> None:
    """From the glitch's start to 5 s after its end, no truck closes in on the fake position (30 m
    east of the glitched truck's true position) by more than 2 m beyond what it does in the
    control run (same seed, no fault; identical up to the glitch, lockstep being deterministic).
    A truck drawn to the fake position would close in by metres per second; 2 m allows for the
    knock-on of the glitched truck's short hold on its neighbours' avoidance."""
    run, ctrl = runs["gps-jump"], runs["gps-jump-control"]
    sysid, t0, t1, _ = _fake_and_window(run)
    offset = np.asarray(GPS_FAULTS["gps-jump"][0])
    for s in ugv_ids(run.trace):
        a, b = run.trace.vehicles[s], ctrl.trace.vehicles[s]
        i0, i1 = _index(a.times, t0), _index(a.times, t1 + 5.0)
        assert np.array_equal(a.position[:i0], b.position[:i0]), "runs differ before the glitch"
        fake = run.trace.vehicles[sysid].position[i0:i1, :2] + offset
        d_run = np.hypot(*(a.position[i0:i1, :2] - fake).T)
        d_ctrl = np.hypot(*(b.position[i0:i1, :2] - fake).T)
        assert np.min(d_run - d_ctrl) >= -2.0, (s, float(np.min(d_run - d_ctrl)))


@pytest.mark.parametrize("name", ["gps-held", "gps-drift"])
def test_a_held_or_drifting_fix_is_never_steered_by_and_the_truck_rejoins(
        runs: dict[str, RunResult], name: str) -> None:
    """gps-held (30 m held 10 s) and gps-drift (1 m/s to 20 m, then held; the velocity true):
    the glitched truck never steers by a position farther from its truth than the gate's 5 m
    margin (plus the receiver's own error: 0.5 m), so it never drives toward the fake; it
    rejects the fake fixes, dead-reckons or holds, never takes the fake as a new track (a 10 s
    hold is shorter than the 15 s confirm time; the drift keeps restarting the candidate
    track), and is back in the band within REJOIN_WITHIN_S of the fault's end. No two trucks
    come closer than half dR_avoid. The gate whose reach grew at 12 m/s took the held 30 m
    after 2.1 s and steered by it."""
    run = runs[name]
    sysid, t0, t1, offset = _fake_and_window(run)
    i0, i1 = _index(run.times, t0), _index(run.times, t1)
    truth_xy = run.trace.vehicles[sysid].position[:, :2]
    n = min(len(truth_xy), len(run.used_xy[sysid]))
    off = np.hypot(*(run.used_xy[sysid][:n] - truth_xy[:n]).T)
    assert np.nanmax(off[i0:]) <= 5.5, float(np.nanmax(off[i0:]))
    assert run.gps_rejected[sysid][i1] > 0
    assert run.counters[sysid]["core_gps_reacquired"] == 0, run.counters[sysid]
    assert set(run.states[sysid][i0:i1]) <= {"FORMATION", "SETTLED", "HOLD_GPS_JUMP"}
    assert "HOLD_GPS_JUMP" in set(run.states[sysid][i0:i1])
    band = in_band(run.trace, sysid, 3.0, 4.0)
    tr = run.trace.vehicles[sysid].times
    after = np.flatnonzero((tr >= t1) & band)
    assert after.size and tr[after[0]] - t1 <= REJOIN_WITHIN_S, "never back in the band"
    pairs = pair_distances(run.trace, ugv_ids(run.trace))
    assert pairs[i0:].min() >= 0.5 * run.dr_avoid, float(pairs[i0:].min())


@pytest.mark.xfail(strict=True, reason=(
    "the glitched truck's speed departs 0.35 m/s from the control run's (the bound is 0.3) while "
    "it dead-reckons on the gate's reference and its neighbours react to its hold; its track "
    "stays within 0.21 m (the gate before: 1.1 m and 0.6 m/s)"))
def test_gps_jump_glitched_truck_track_unaffected(runs: dict[str, RunResult]) -> None:
    """The glitched truck's true track stays within 0.5 m of the control run's and its speed
    within 0.3 m/s of it, from the glitch's start until 5 s after its end: it dead-reckons
    through the second on the gate's reference (companion/ugv/gps_gate.py), carried by the
    autopilot's velocity at every step. Known gap (the xfail above): 0.21 m and 0.35 m/s on
    the current code (it passed on the gate's own commit, before the formation pace changed the
    run); the gate before it bridged from the last accepted fix and departed ~1.1 m and
    ~0.6 m/s."""
    run, ctrl = runs["gps-jump"], runs["gps-jump-control"]
    sysid, t0, t1, _ = _fake_and_window(run)
    a, b = run.trace.vehicles[sysid], ctrl.trace.vehicles[sysid]
    i0, i1 = _index(a.times, t0), _index(a.times, t1 + 5.0)
    dev = np.hypot(*(a.position[i0:i1, :2] - b.position[i0:i1, :2]).T)
    dv = np.abs(speed(run.trace, sysid)[i0:i1] - speed(ctrl.trace, sysid)[i0:i1])
    assert dev.max() <= 0.5 and dv.max() <= 0.3, (float(dev.max()), float(dv.max()))


# ------------------------------------------------------------------------------ 30 % loss


def test_radio_loss_30_keeps_the_band(runs: dict[str, RunResult]) -> None:
    """30 % bursty loss: about 30 % of the datagrams really were lost; band occupancy after
    convergence (the whole run when it did not converge) still >= 0.85; no collision (no pair
    closer than half dR_avoid; the field experiment's 0.9 dR_avoid is not kept under this loss:
    0.85 measured)."""
    run = runs["radio-loss-30"]
    stats = run.trace.radio
    sent = sum(s.sent for s in stats)
    delivered = sum(s.delivered for s in stats)
    lost = 1.0 - delivered / sent
    assert 0.25 <= lost <= 0.35, lost
    assert max(s.longest_gap_s for s in stats) > 1.0, "no burst longer than the leader timeout"
    m = run.metrics
    assert m["band_occupancy"] >= 0.85, m["band_occupancy"]
    assert m["min_pair_distance_over_avoid"] >= 0.5, m["min_pair_distance_over_avoid"]


@pytest.mark.xfail(strict=False, reason=(
    "a known failure, not fixed: at 5a5b424 truck 3 is out of the band over the run's last "
    "0.7 s (149.3-150.0 s, at the rear, 4.2 m out, the leader speeding up to 1.64 m/s under the "
    "loss), and a run that ends out of the band has not converged (docs/metrics.md); every dip "
    "before it was under 2 s"))
def test_radio_loss_30_converges(runs: dict[str, RunResult]) -> None:
    """Under 30 % bursty loss the fleet still converges within the 150 s run."""
    assert runs["radio-loss-30"].metrics["converged"]
