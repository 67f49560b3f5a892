"""HeadingHold: the formation heading a follower steers by, held and rate-limited
(companion/formation/heading.py; docs/equations.md, "Beyond the paper")."""

from __future__ import annotations

import math

import pytest

from companion.formation.heading import HeadingHold, TurnRate, turn_toward

RATE = math.radians(10.0)


def test_turn_toward_takes_the_short_way_and_stops_on_target():
    assert turn_toward(0.0, 0.5, 0.1) == pytest.approx(0.1)
    assert turn_toward(0.0, 0.05, 0.1) == pytest.approx(0.05)
    # across +-pi: from 170 to -170 degrees is +20, not -340
    assert turn_toward(math.radians(170), math.radians(-170), math.radians(5)) == pytest.approx(
        math.radians(175))


def test_broadcast_is_followed_and_its_first_value_taken_as_it_is():
    h = HeadingHold(RATE, 10.0)
    assert h.update(0.0, 1.0, 0.0) == pytest.approx(1.0)
    # a broadcast turning at 5 deg/s (the alpha's own limit) is followed exactly
    for k in range(1, 20):
        phi = 1.0 + math.radians(5.0) * 0.1 * k
        assert h.update(0.1 * k, phi, -2.0) == pytest.approx(phi)


def test_stale_broadcast_is_held_then_turned_from_at_the_rate():
    h = HeadingHold(RATE, 3.0)
    h.update(0.0, math.pi / 2, 0.0)
    # stale: the fallback (the leader's yaw, 90 degrees off) is ignored while held
    for k in range(1, 31):
        assert h.update(0.1 * k, None, 0.0) == pytest.approx(math.pi / 2)
    assert h.holding(3.0) and not h.holding(3.1)
    # after the hold: toward the fallback at no more than RATE
    out = h.update(4.0, None, 0.0)
    assert out == pytest.approx(math.pi / 2 - RATE * 1.0)
    # the broadcast comes back: turned back at the rate, not snapped
    back = h.update(4.5, math.pi / 2, 0.0)
    assert back == pytest.approx(out + RATE * 0.5)


def test_nothing_broadcast_falls_back_and_no_target_keeps_the_last():
    h = HeadingHold(RATE, 10.0)
    assert h.update(0.0, None, None) is None
    assert h.update(0.1, None, 0.3) == pytest.approx(0.3)
    assert h.update(0.2, math.nan, None) == pytest.approx(0.3)
    h.reset()
    assert h.heading is None and h.broadcast is None


def test_parameters_are_checked():
    for rate, hold in ((0.0, 1.0), (math.inf, 1.0), (1.0, -1.0), (1.0, math.nan)):
        with pytest.raises(ValueError):
            HeadingHold(rate, hold)


def test_turn_rate_follows_a_stepped_heading_and_is_limited():
    """A heading broadcast at 5 Hz turning at 0.1 rad/s, sampled at 20 Hz (held between
    broadcasts): the low-passed rate settles at 0.1; across the +-pi seam too; a jump is
    limited to ``max_rate``; reset starts from 0."""
    rate = TurnRate(tau_s=0.5, max_rate=1.0)
    assert rate.update(0.0, 3.0) == 0.0
    for k in range(1, 200):
        t = 0.05 * k
        broadcast = 3.0 + 0.1 * (0.2 * math.floor(t / 0.2))
        got = rate.update(t, math.remainder(broadcast, math.tau))
    assert got == pytest.approx(0.1, abs=0.02)
    jump = TurnRate(tau_s=0.5, max_rate=0.2)
    jump.update(0.0, 0.0)
    for k in range(1, 40):
        r = jump.update(0.05 * k, 2.0)
    assert 0.0 <= r <= 0.2
    jump.reset()
    assert jump.rate == 0.0 and jump.update(5.0, 1.0) == 0.0
