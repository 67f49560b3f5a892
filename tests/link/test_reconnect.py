"""The vehicle link's recovery decisions (companion.link.reconnect) on a made-up clock: the
reopening back-off, one loss and one return per outage, the status text, and when a listening
UDP link may let go of its autopilot's address (only after silence, never while it is heard)."""

from __future__ import annotations

import pytest

from companion.link.reconnect import Backoff, LinkRecovery


def _attempt_times(link: LinkRecovery, lost_at: float, until: float, dt: float = 0.05
                   ) -> list[float]:
    """The times a loop stepping every ``dt`` tries to reopen a link lost at ``lost_at`` whose
    every attempt fails."""
    assert link.lost(lost_at, "gone")
    times = []
    steps = int(round((until - lost_at) / dt))
    for k in range(1, steps + 1):
        now = round(lost_at + k * dt, 6)
        if link.reopen_due(now):
            times.append(now)
            link.reopen_failed(now, "still gone")
    return times


def test_backoff_doubles_from_half_a_second_to_its_cap() -> None:
    b = Backoff()
    assert [b.delay(n) for n in range(6)] == [0.5, 1.0, 2.0, 2.0, 2.0, 2.0]
    assert Backoff(0.5, 2.0, 5.0).delay(3) == 4.0 and Backoff(0.5, 2.0, 5.0).delay(4) == 5.0
    assert b.delay(10_000) == 2.0


@pytest.mark.parametrize("kwargs", [{"first_s": 0.0}, {"factor": 0.5}, {"max_s": 0.1},
                                    {"first_s": float("nan")}])
def test_backoff_refuses_nonsense(kwargs: dict) -> None:
    with pytest.raises(ValueError):
        Backoff(**kwargs)


def test_attempts_follow_the_backoff_while_the_port_is_missing() -> None:
    link = LinkRecovery(silence_s=1.0)
    assert _attempt_times(link, 10.0, 20.0) == [10.5, 11.5, 13.5, 15.5, 17.5, 19.5]
    assert link.failed_attempts == 6 and link.last_error == "still gone"


def test_a_loss_is_reported_once_and_its_return_with_attempts_and_downtime() -> None:
    link = LinkRecovery(silence_s=1.0)
    assert not link.down and link.reopened(5.0) is None and not link.reopen_due(5.0)
    assert link.lost(100.0, "read failed: [Errno 5] Input/output error")
    assert not link.lost(100.2, "write failed: [Errno 5] Input/output error")
    assert link.error == "read failed: [Errno 5] Input/output error"
    assert not link.reopen_due(100.49) and link.reopen_due(100.5)
    link.reopen_failed(100.5, "could not open port")
    link.reopen_failed(101.5, "could not open port: permission denied")
    assert link.status(103.2) == "vehicle link down 3.2 s (reopening, attempt 3)"
    assert link.reopen_due(103.5)
    outage = link.reopened(103.5)
    assert outage is not None
    assert (outage.attempts, outage.downtime_s) == (3, 3.5)
    assert outage.error == "read failed: [Errno 5] Input/output error"
    assert outage.last_error == "could not open port: permission denied"
    assert not link.down and link.status(104.0) is None and not link.reopen_due(200.0)
    # the next outage starts its back-off afresh
    assert link.lost(300.0, "gone again")
    assert not link.reopen_due(300.4) and link.reopen_due(300.5)


def test_a_port_that_fails_again_at_once_continues_its_outage() -> None:
    """A device that opens and errors straight away is not a loss and a return every half
    second: the outage goes on and the back-off with it."""
    link = LinkRecovery(silence_s=1.0, settle_s=5.0)
    assert link.lost(0.0, "read failed")
    link.reopen_failed(0.5, "missing")
    first = link.reopened(1.5)
    assert first is not None and first.attempts == 2
    assert not link.lost(1.6, "read failed again")           # within settle_s: no new loss
    assert link.down and link.down_since == 0.0 and link.error == "read failed"
    assert not link.reopen_due(3.5) and link.reopen_due(3.6)  # delay(2) = 2 s, not 0.5 s
    again = link.reopened(3.6)
    assert again is not None and (again.attempts, again.downtime_s) == (3, 3.6)
    assert link.lost(20.0, "a new outage")                   # long after: a loss of its own
    assert link.down_since == 20.0 and link.failed_attempts == 0


def test_a_port_back_after_seven_seconds_is_reopened_within_the_cap() -> None:
    """The issue's case: a USB autopilot rebooting, its port gone for 7 s."""
    for lost_at in (0.0, 0.3, 1.7):
        link = LinkRecovery(silence_s=1.0)
        link.lost(lost_at, "gone")
        back_at = lost_at + 7.0
        now = lost_at
        while True:
            now = round(now + 0.05, 6)
            if link.reopen_due(now):
                if now < back_at:
                    link.reopen_failed(now, "missing")
                else:
                    break
        assert now - back_at <= link.backoff.max_s + 0.05


def test_a_heard_autopilot_keeps_its_pin_however_long_the_link_runs() -> None:
    link = LinkRecovery(silence_s=1.0)
    assert link.observe_pin(0.0, None) is None
    first = link.observe_pin(0.5, "10.0.0.2:14550")
    assert first is not None and first.previous is None and first.after_s is None
    assert link.observe_pin(0.6, "10.0.0.2:14550") is None
    for k in range(1, 2000):
        assert not link.release_due(0.5 + k * 0.05, silent_s=0.1 * (k % 10))


def test_a_silent_pin_is_released_once_and_the_next_pin_is_logged_with_the_old_one() -> None:
    link = LinkRecovery(silence_s=1.0)
    link.observe_pin(0.0, "10.0.0.2:40000")
    assert not link.release_due(5.0, silent_s=1.0)      # exactly the timeout: still alive
    assert link.release_due(5.0, silent_s=1.01)
    assert link.release(5.0) == "10.0.0.2:40000"
    assert link.listening and not link.release_due(6.0, silent_s=2.0)
    assert link.status(8.5) == ("vehicle link listening for its autopilot on any address for "
                                "3.5 s")
    again = link.observe_pin(9.0, "10.0.0.2:40100")
    assert again is not None
    assert (again.address, again.previous, again.after_s) == ("10.0.0.2:40100",
                                                              "10.0.0.2:40000", 4.0)
    assert not link.listening and link.status(9.0) is None


def test_a_new_pin_gets_a_full_timeout_before_it_can_be_released() -> None:
    """A sender pinned while the autopilot is still silent (its first messages not yet read)
    is not let go at once: at most one release per timeout, so no flapping."""
    link = LinkRecovery(silence_s=1.0)
    link.observe_pin(0.0, "a:1")
    link.release(3.0)
    link.observe_pin(3.2, "b:2")
    assert not link.release_due(3.3, silent_s=3.3)
    assert not link.release_due(4.2, silent_s=4.2)
    assert link.release_due(4.25, silent_s=4.25)


def test_no_release_while_the_transport_is_down() -> None:
    link = LinkRecovery(silence_s=1.0)
    link.observe_pin(0.0, "a:1")
    link.lost(1.0, "socket error")
    assert not link.release_due(5.0, silent_s=5.0)
    link.reopened(5.0)
    assert link.release_due(5.0, silent_s=5.0)


def test_silence_must_be_positive() -> None:
    with pytest.raises(ValueError):
        LinkRecovery(silence_s=0.0)
