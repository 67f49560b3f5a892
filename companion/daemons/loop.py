"""The daemon's loop: ``step(now)`` at a fixed rate until a stop signal, with the watchdog.

:func:`run_loop` calls ``step(now)`` at a fixed rate on a clock until a stop event is set,
reports overruns, and pings the systemd watchdog (:mod:`companion.daemons.sdnotify`) after each
step that returned, so a hung core gets the service restarted. :class:`StopSignals` turns
SIGTERM/SIGINT into that stop event; the caller then runs its own safe exit (a UGV brakes and
releases its overrides, a UAV lands) before returning. :func:`wall_time` is the Unix clock the
shell hands to signing.
"""

from __future__ import annotations

import math
import signal
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from types import FrameType
from typing import Any

from companion.clock import Clock
from companion.daemons.sdnotify import SdNotifier

__all__ = ["LoopStats", "StopSignals", "run_loop", "wall_time"]


class StopSignals:
    """Install handlers that set ``stop`` on SIGTERM / SIGINT (and remember which came).

    Use as a context manager (the previous handlers come back on exit). A second signal while
    stopping is only recorded: the safe exit is never interrupted by signals; systemd's
    TimeoutStopSec (then SIGKILL) is the backstop.
    """

    def __init__(
        self,
        stop: threading.Event | None = None,
        signals: Iterable[int] = (signal.SIGTERM, signal.SIGINT),
    ) -> None:
        self.stop = stop if stop is not None else threading.Event()
        self.signals = tuple(signals)
        self.received: list[str] = []
        self._previous: dict[int, Any] = {}

    def _handler(self, signum: int, frame: FrameType | None) -> None:
        self.received.append(signal.Signals(signum).name)
        self.stop.set()

    def install(self) -> StopSignals:
        for sig in self.signals:
            self._previous[sig] = signal.signal(sig, self._handler)
        return self

    def restore(self) -> None:
        for sig, previous in self._previous.items():
            signal.signal(sig, previous)
        self._previous.clear()

    def __enter__(self) -> StopSignals:
        return self.install()

    def __exit__(self, *exc: object) -> None:
        self.restore()


@dataclass(slots=True)
class LoopStats:
    """What a loop did: steps run, overruns (a step ending past the next deadline), steps that
    raised, the worst lateness and step time (s), watchdog pings, and its start and stop on the
    loop's clock; :meth:`rate` is the steps per second over that span."""

    iterations: int = 0
    overruns: int = 0
    errors: int = 0
    max_lateness: float = 0.0
    max_step_time: float = 0.0
    watchdog_pings: int = 0
    started: float = math.nan
    stopped: float = math.nan

    def rate(self) -> float:
        span = self.stopped - self.started
        return self.iterations / span if span > 0 else math.nan


def run_loop(
    step: Callable[[float], Any],
    rate_hz: float,
    clock: Clock,
    stop_event: threading.Event,
    on_overrun: Callable[[float, float], None] | None = None,
    watchdog: SdNotifier | None = None,
    on_error: Callable[[BaseException], bool] | None = None,
    max_iterations: int | None = None,
) -> LoopStats:
    """Call ``step(now)`` every ``1 / rate_hz`` seconds of ``clock`` until ``stop_event`` is set.

    Deadlines are absolute (no drift). A step that ends past the next deadline is an overrun:
    ``on_overrun(now, lateness_s)`` is called and the schedule restarts from now (no burst of
    catch-up steps). Waiting uses ``stop_event.wait`` so a stop request ends the wait at once.
    After each step that returned, ``watchdog`` (if it has a watchdog interval) is pinged when
    due. If ``step`` raises, ``on_error(exc)`` decides: true continues, false re-raises (no
    ``on_error``: re-raise); either way no ping is sent for that step.
    """
    if not rate_hz > 0:
        raise ValueError(f"loop rate must be positive, got {rate_hz}")
    period = 1.0 / rate_hz
    stats = LoopStats(started=clock.now())
    ping_every = watchdog.watchdog_interval if watchdog is not None else None
    next_ping = stats.started
    deadline = stats.started
    try:
        while not stop_event.is_set():
            now = clock.now()
            try:
                step(now)
            except Exception as exc:
                stats.errors += 1
                if on_error is None or not on_error(exc):
                    raise
            else:
                if ping_every is not None and watchdog is not None and now >= next_ping:
                    if watchdog.watchdog():
                        stats.watchdog_pings += 1
                    next_ping = now + ping_every
            stats.iterations += 1
            after = clock.now()
            stats.max_step_time = max(stats.max_step_time, after - now)
            if max_iterations is not None and stats.iterations >= max_iterations:
                break
            deadline += period
            lateness = after - deadline
            if lateness > 0:
                stats.overruns += 1
                stats.max_lateness = max(stats.max_lateness, lateness)
                if on_overrun is not None:
                    on_overrun(after, lateness)
                deadline = after
                continue
            stop_event.wait(deadline - after)
    finally:
        stats.stopped = clock.now()
    return stats


def wall_time() -> float:
    """Unix seconds: the wall clock the shell hands to signing (``FleetSigning.wall_clock``)."""
    return time.time()
