"""The GPS plausibility gate (companion.ugv.gps_gate): a fixed margin around a dead-reckoned
reference, never a reach that grows with time (issue 17); recovery from a real jump."""

from __future__ import annotations

import math

import pytest

from companion.ugv.gps_gate import GpsGate

DT = 0.1  # the autopilot's 10 Hz position


def drive(gate, t0, t1, position, velocity=(1.0, 0.0)):
    """Feed fixes at 10 Hz from ``t0`` to ``t1`` (exclusive); ``position(t)`` is the fix.
    Returns the times of the accepted ones."""
    ok = []
    k = 0
    while t0 + k * DT < t1 - 1e-9:
        t = round(t0 + k * DT, 6)
        if gate.check(t, position(t), velocity, t):
            ok.append(t)
        k += 1
    return ok


def truth(t):
    return (1.0 * t, 0.0)


def test_a_held_offset_is_rejected_for_as_long_as_it_is_held_below_the_confirm_time():
    """A 30 m offset held for 10 s and a 10 m one held 14 s: every fix rejected (the old gate,
    its reach growing at 12 m/s, took 10 m after 0.5 s and 30 m after 2.1 s); truth again is
    taken at once."""
    for offset, held in ((30.0, 10.0), (10.0, 14.0)):
        gate = GpsGate(margin=5.0, tau_s=20.0, confirm_s=15.0)
        assert len(drive(gate, 0.0, 20.0, truth)) == 200
        fake = lambda t, o=offset: (t + o, 0.0)  # noqa: E731
        assert drive(gate, 20.0, 20.0 + held, fake) == []
        back = drive(gate, 20.0 + held, 40.0 + held, truth)
        assert back[0] == pytest.approx(20.0 + held) and len(back) == 200
        assert gate.reacquired == 0


def test_dead_reckoning_carries_the_reference_on_the_velocity_for_its_limit():
    gate = GpsGate(5.0, 20.0, 15.0)
    drive(gate, 0.0, 10.0, truth)
    drive(gate, 10.0, 11.5, lambda t: (t + 30.0, 0.0))
    assert gate.dead_reckoned(11.4, limit=2.0) == pytest.approx((11.4, 0.0), abs=0.05)
    drive(gate, 11.5, 12.5, lambda t: (t + 30.0, 0.0))
    assert gate.dead_reckoned(12.4, limit=2.0) is None


def test_a_slow_drift_is_caught_and_never_taken_as_a_new_track():
    """1 m/s of drift to 20 m, held 10 s more: the reference follows at most
    ``rate * tau (1 - exp(-t / tau))`` before the margin is crossed (at ~5.8 s); the candidate
    track, anchored and dead-reckoned, keeps restarting while the drift goes on, so even 15 s of
    confirm time is never met."""
    gate = GpsGate(5.0, 20.0, 15.0)
    drive(gate, 0.0, 20.0, truth)

    def drifting(t):
        return (t + min(t - 20.0, 20.0), 0.0)

    ok = drive(gate, 20.0, 50.0, drifting)
    assert ok and max(ok) - 20.0 < 6.5
    assert gate.ref[0] - 50.0 < 2.0       # the reference was led at most ~1 m off truth
    assert gate.reacquired == 0
    back = drive(gate, 50.0, 60.0, truth)
    assert back and back[0] < 50.05


def test_a_real_jump_is_taken_once_the_new_track_has_held_for_the_confirm_time():
    gate = GpsGate(5.0, 20.0, 15.0)
    drive(gate, 0.0, 10.0, truth)
    moved = drive(gate, 10.0, 40.0, lambda t: (t + 8.0, 3.0))
    assert moved[0] == pytest.approx(25.0) and gate.reacquired == 1
    assert len(moved) == 150


def test_a_stale_fix_seen_again_is_no_confirmation_and_bad_gates_are_refused():
    gate = GpsGate(5.0, 20.0, 1.0)
    gate.check(0.0, (0.0, 0.0), (0.0, 0.0), 0.0)
    for k in range(1, 40):  # the same stale fix (one fix time) for 4 s
        assert not gate.check(0.1 * k, (50.0, 0.0), (0.0, 0.0), 0.1)
    assert gate.rejected == 1
    for bad in ({"margin": 0.0}, {"tau_s": math.inf}, {"confirm_s": -1.0}):
        kw = {"margin": 5.0, "tau_s": 20.0, "confirm_s": 15.0, **bad}
        with pytest.raises(ValueError, match=next(iter(bad))):
            GpsGate(**kw)
