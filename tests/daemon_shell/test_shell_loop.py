"""The daemon shell: fixed-rate loop, overruns, watchdog pings, SIGTERM, JSON logs."""

from __future__ import annotations

import io
import json
import logging
import os
import signal
import socket
import subprocess
import sys
import textwrap
import threading
import time
from pathlib import Path

import numpy as np
import pytest

from companion.clock import WallClock
from companion.daemons.logs import EventLog, setup_logging
from companion.daemons.loop import StopSignals, run_loop
from companion.daemons.sdnotify import SdNotifier

pytestmark = pytest.mark.realtime  # the loop's rate, overruns and watchdog pings on the wall clock

REPO = Path(__file__).resolve().parents[2]


def test_loop_keeps_its_rate():
    stop = threading.Event()
    times: list[float] = []

    def step(now: float) -> None:
        times.append(now)
        if len(times) >= 40:
            stop.set()

    stats = run_loop(step, 50.0, WallClock(), stop)
    assert stats.iterations == 40 and stats.errors == 0
    dt = np.diff(times)
    assert np.median(dt) == pytest.approx(0.02, abs=0.003)
    assert times[-1] - times[0] == pytest.approx(39 * 0.02, abs=0.03)
    assert stats.rate() == pytest.approx(50.0, rel=0.15)


def test_overruns_reported_and_no_catch_up_burst():
    stop = threading.Event()
    times: list[float] = []
    overruns: list[float] = []

    def step(now: float) -> None:
        times.append(now)
        if len(times) == 3:
            time.sleep(0.1)

    stats = run_loop(step, 100.0, WallClock(), stop,
                     on_overrun=lambda now, late: overruns.append(late), max_iterations=8)
    assert stats.overruns == 1 and len(overruns) == 1 and overruns[0] > 0.05
    gaps = np.diff(times[3:])
    assert np.all(gaps > 0.007)


def test_errors_go_to_on_error():
    stop = threading.Event()
    seen: list[BaseException] = []

    def step(now: float) -> None:
        raise RuntimeError("boom")

    stats = run_loop(step, 200.0, WallClock(), stop, on_error=lambda e: seen.append(e) or True,
                     max_iterations=3)
    assert stats.errors == 3 and len(seen) == 3
    with pytest.raises(RuntimeError):
        run_loop(step, 200.0, WallClock(), stop)


def test_watchdog_pinged_from_the_loop(tmp_path):
    path = tmp_path / "notify.sock"
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(str(path))
    manager.setblocking(False)
    try:
        notifier = SdNotifier({"NOTIFY_SOCKET": str(path), "WATCHDOG_USEC": "100000"})
        stop = threading.Event()
        threading.Timer(0.5, stop.set).start()
        stats = run_loop(lambda now: None, 100.0, WallClock(), stop, watchdog=notifier)
        pings = []
        while True:
            try:
                pings.append(manager.recv(64))
            except BlockingIOError:
                break
        assert set(pings) == {b"WATCHDOG=1\n"}
        assert 7 <= len(pings) == stats.watchdog_pings <= 12
    finally:
        manager.close()


def test_stop_signals_set_the_event_in_process():
    with StopSignals() as signals:
        threading.Timer(0.1, os.kill, (os.getpid(), signal.SIGTERM)).start()
        stats = run_loop(lambda now: None, 100.0, WallClock(), signals.stop)
    assert signals.received == ["SIGTERM"]
    assert 0.05 < stats.stopped - stats.started < 1.0
    assert signal.getsignal(signal.SIGTERM) is signal.SIG_DFL


def test_event_log_json_lines():
    stream = io.StringIO()
    handler = setup_logging(logging.INFO, stream)
    try:
        log = EventLog("companion.test")
        log.info("leader_lost", sysid=1, age=np.float64(1.25), pos=np.array([1.0, 2.0]),
                 name="ugv-2", bad=float("nan"))
        log.debug("hidden")
        for t in (0.0, 0.1, 0.2, 1.5):
            log.throttled("k", t, 1.0, logging.WARNING, "gps_glitch")
        logging.getLogger("pymavlink").warning("library %s", "record")
    finally:
        logging.getLogger().removeHandler(handler)
    lines = [json.loads(x) for x in stream.getvalue().splitlines()]
    assert len(lines) == 4
    first = lines[0]
    assert first["event"] == "leader_lost" and first["level"] == "info"
    assert first["logger"] == "companion.test" and first["sysid"] == 1
    assert first["age"] == 1.25 and first["pos"] == [1.0, 2.0]
    assert first["name_"] == "ugv-2" and first["bad"] == "nan"
    assert [x["event"] for x in lines[1:3]] == ["gps_glitch", "gps_glitch"]
    assert lines[2]["suppressed"] == 2
    assert lines[3]["event"] == "library record"


DAEMON = textwrap.dedent(
    """
    import logging, sys
    from companion.clock import WallClock
    from companion.daemons.logs import EventLog, setup_logging
    from companion.daemons.loop import StopSignals, run_loop
    from companion.daemons.sdnotify import SdNotifier

    setup_logging()
    log = EventLog("companion.fake")
    notifier = SdNotifier()
    with StopSignals() as signals:
        notifier.ready(status="running")
        log.info("started", rate_hz=50)
        stats = run_loop(lambda now: None, 50.0, WallClock(), signals.stop, watchdog=notifier)
        notifier.stopping(status="safe exit")
        log.info("safe_exit", signal=signals.received[0], iterations=stats.iterations)
    sys.exit(0)
    """
)


def test_sigterm_stops_a_real_daemon_process(tmp_path):
    path = tmp_path / "notify.sock"
    manager = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    manager.bind(str(path))
    manager.settimeout(5.0)
    env = dict(os.environ, NOTIFY_SOCKET=str(path), WATCHDOG_USEC="200000",
               PYTHONPATH=str(REPO))
    env.pop("WATCHDOG_PID", None)
    proc = subprocess.Popen([sys.executable, "-c", DAEMON], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        assert manager.recv(256) == b"READY=1\nSTATUS=running\n"
        pings = 0
        deadline = time.monotonic() + 5.0
        while pings < 3 and time.monotonic() < deadline:
            if manager.recv(256) == b"WATCHDOG=1\n":
                pings += 1
        assert pings == 3
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=10)
        assert proc.returncode == 0, err
        messages = []
        while True:
            msg = manager.recv(256)
            messages.append(msg)
            if msg.startswith(b"STOPPING=1"):
                break
        assert messages[-1] == b"STOPPING=1\nSTATUS=safe exit\n"
        events = [json.loads(line) for line in out.splitlines()]
        assert [e["event"] for e in events] == ["started", "safe_exit"]
        assert events[1]["signal"] == "SIGTERM" and events[1]["iterations"] > 10
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=5)
        manager.close()
