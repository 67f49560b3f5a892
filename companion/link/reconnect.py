"""When a vehicle link is opened again, and when a listening UDP link lets go of its autopilot.

The decisions only: no I/O and no clock (the daemon shell passes ``now``, the endpoint does the
reopening), so the schedule is tested with made-up times.

* A link whose transport failed (a serial device that vanished when a USB autopilot rebooted, a
  TCP connection closed) is reopened with back-off: the first attempt :attr:`Backoff.first_s`
  after the loss, each later one ``factor`` times further on, at most :attr:`Backoff.max_s`
  apart. An attempt is one ``open()`` that fails at once while the device is missing, so the cap
  is short: a port that returns is reopened within ``max_s``. A link that fails again within
  ``settle_s`` of being reopened (a port that opens and errors at once) continues its outage:
  no new loss is reported, and the back-off goes on from where it was instead of hammering.
* A ``udpin`` link pinned to its autopilot's address (the kernel drops every other sender) lets
  go of it only after ``silence_s`` without a message from the autopilot *and* since the pin, so
  an autopilot that comes back from a new address (a restarted process, a new DHCP lease) is
  heard again, while one that is alive keeps its pin whatever else sends to the port.
"""

from __future__ import annotations

import math
from collections.abc import Hashable
from dataclasses import dataclass


@dataclass(frozen=True)
class Backoff:
    """Delays between reopening attempts: ``first_s``, times ``factor`` each time, up to
    ``max_s``."""

    first_s: float = 0.5
    factor: float = 2.0
    max_s: float = 2.0

    def __post_init__(self) -> None:
        if not (math.isfinite(self.first_s) and self.first_s > 0):
            raise ValueError(f"first_s must be a positive number of seconds, got {self.first_s}")
        if not (math.isfinite(self.factor) and self.factor >= 1.0):
            raise ValueError(f"factor must be at least 1, got {self.factor}")
        if not (math.isfinite(self.max_s) and self.max_s >= self.first_s):
            raise ValueError(f"max_s must be at least first_s ({self.first_s}), got {self.max_s}")

    def delay(self, failed: int) -> float:
        """Seconds until the next attempt once ``failed`` attempts have failed (0: from the
        loss to the first attempt)."""
        if failed < 0:
            raise ValueError(f"failed must be >= 0, got {failed}")
        if failed >= 64:
            return self.max_s
        return min(self.max_s, self.first_s * self.factor ** failed)


@dataclass(frozen=True)
class Outage:
    """A transport outage that ended: how many attempts it took (the one that worked
    included), how long the link was down, the error that took it down and the last attempt's."""

    attempts: int
    downtime_s: float
    error: str
    last_error: str


@dataclass(frozen=True)
class PinChange:
    """A listening link was pinned to ``address``; ``previous`` is the address it let go of
    (None at the first pin) and ``after_s`` how long it listened unpinned (None at the first)."""

    address: Hashable
    previous: Hashable | None
    after_s: float | None


class LinkRecovery:
    """The state of one vehicle link: up or down since when, the reopening schedule, and the
    pin of a listening UDP link. Every method takes ``now`` (seconds, any monotonic origin)."""

    def __init__(self, silence_s: float, backoff: Backoff | None = None,
                 settle_s: float = 5.0) -> None:
        if not (math.isfinite(silence_s) and silence_s > 0):
            raise ValueError(f"silence_s must be a positive number of seconds, got {silence_s}")
        if not settle_s >= 0:
            raise ValueError(f"settle_s must be >= 0, got {settle_s}")
        self.silence_s = float(silence_s)
        self.backoff = backoff or Backoff()
        self.settle_s = float(settle_s)
        self._last: tuple[float, float, int, str] | None = None
        self.down_since: float | None = None
        self.error = ""
        self.last_error = ""
        self.failed_attempts = 0
        self.next_attempt_at = math.inf
        self.pinned: Hashable | None = None
        self.pinned_at: float | None = None
        self.released: Hashable | None = None
        self.released_at: float | None = None

    # ------------------------------------------------------------------ transport
    @property
    def down(self) -> bool:
        return self.down_since is not None

    def lost(self, now: float, error: str) -> bool:
        """The transport failed with ``error``: true when that starts an outage (to be logged
        once), false while the link is already down or when it failed again within
        ``settle_s`` of its last reopening (the outage then goes on)."""
        if self.down_since is not None:
            return False
        if self._last is not None and now - self._last[0] < self.settle_s:
            _, self.down_since, self.failed_attempts, self.error = self._last
            self.failed_attempts += 1
            self.last_error = error
            self.next_attempt_at = now + self.backoff.delay(self.failed_attempts)
            return False
        self.down_since = now
        self.error = error
        self.last_error = error
        self.failed_attempts = 0
        self.next_attempt_at = now + self.backoff.delay(0)
        return True

    def reopen_due(self, now: float) -> bool:
        """Whether the link is down and its next attempt is due."""
        return self.down_since is not None and now >= self.next_attempt_at

    def reopen_failed(self, now: float, error: str) -> None:
        """An attempt failed with ``error``: the next one is a back-off step later."""
        if self.down_since is None:
            return
        self.failed_attempts += 1
        self.last_error = error
        self.next_attempt_at = now + self.backoff.delay(self.failed_attempts)

    def reopened(self, now: float) -> Outage | None:
        """An attempt worked: the outage that ended (None if the link was not down)."""
        if self.down_since is None:
            return None
        outage = Outage(self.failed_attempts + 1, now - self.down_since, self.error,
                        self.last_error)
        self._last = (now, self.down_since, self.failed_attempts, self.error)
        self.down_since = None
        self.failed_attempts = 0
        self.next_attempt_at = math.inf
        return outage

    # ------------------------------------------------------------------ pin
    def observe_pin(self, now: float, address: Hashable | None) -> PinChange | None:
        """The listening link's pinned address at ``now``: a :class:`PinChange` when it was
        pinned to an address since the last observation."""
        if address is None or address == self.pinned:
            return None
        change = PinChange(address, self.released,
                           None if self.released_at is None else now - self.released_at)
        self.pinned, self.pinned_at = address, now
        return change

    def release_due(self, now: float, silent_s: float) -> bool:
        """Whether a pinned listening link should let go of its address: its autopilot was not
        heard for more than ``silence_s`` (``silent_s``: seconds since its last message) and
        the pin itself is older than that (a new pin gets a full timeout to prove itself).
        Never while the transport is down."""
        if self.pinned is None or self.pinned_at is None or self.down_since is not None:
            return False
        return silent_s > self.silence_s and now - self.pinned_at > self.silence_s

    def release(self, now: float) -> Hashable | None:
        """The link let go of its address (returned) and listens for its autopilot again."""
        address = self.pinned
        self.released, self.released_at = address, now
        self.pinned, self.pinned_at = None, None
        return address

    @property
    def listening(self) -> bool:
        """Released and not pinned again yet."""
        return self.released_at is not None and self.pinned is None

    # ------------------------------------------------------------------ reporting
    def status(self, now: float) -> str | None:
        """The link's state for ``systemctl status`` when it is not simply up."""
        if self.down_since is not None:
            return (f"vehicle link down {now - self.down_since:.1f} s "
                    f"(reopening, attempt {self.failed_attempts + 1})")
        if self.listening and self.released_at is not None:
            return (f"vehicle link listening for its autopilot on any address for "
                    f"{now - self.released_at:.1f} s")
        return None
