"""The shell keeps the vehicle link open (Shell.keep_vehicle_link): a serial port that vanished is
reopened on the back-off once it is back, a listening UDP link re-pins after silence, and each
loss and return is one event and a STATUS= line. Made-up times, a real endpoint on a pty or a
socket, a stand-in node (only its links matter here)."""

from __future__ import annotations

import logging
import math
import os
import socket
import threading
import time
import tty
from pathlib import Path
from types import SimpleNamespace

import pytest

from companion.daemons.logs import EventLog
from companion.daemons.shell import DaemonSpec, Shell, load_daemon_config
from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import ConnectionEndpoint, MemoryEndpoint

pytestmark = pytest.mark.realtime  # back-off timing on the wall clock

pytest.importorskip("serial")

CONFIG = Path(__file__).resolve().parents[2] / "configs" / "fleet" / "ugv-2.yaml"
AUTOPILOT = 2


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)

    def events(self) -> list[str]:
        return [r.getMessage() for r in self.records]

    def named(self, event: str) -> list[logging.LogRecord]:
        return [r for r in self.records if r.getMessage() == event]


class _Clock:
    def __init__(self) -> None:
        self.t = 0.0

    def now(self) -> float:
        return self.t


class _Notifier:
    def __init__(self) -> None:
        self.statuses: list[str] = []

    def status(self, text: str) -> None:
        self.statuses.append(text)


class _Telemetry:
    """What the shell reads of the node's telemetry: seconds since the autopilot spoke."""

    def __init__(self) -> None:
        self.heard_at: float | None = None

    def message_age(self, now: float) -> float:
        return math.inf if self.heard_at is None else now - self.heard_at


def _node(vehicle) -> SimpleNamespace:
    links = SimpleNamespace(vehicle=vehicle, bus=SimpleNamespace(endpoint=MemoryEndpoint()),
                            telemetry=_Telemetry())
    return SimpleNamespace(links=links)


@pytest.fixture
def shell():
    records = _Records()
    logger = logging.getLogger("test.link_recovery")
    logger.addHandler(records)
    logger.setLevel(logging.INFO)
    cfg = load_daemon_config(str(CONFIG), "ugv", env={})
    spec = DaemonSpec("companion ugv", "ugv", lambda *a: None, lambda *a: {})
    made = Shell(spec, cfg, EventLog("test.link_recovery"), _Notifier(), _Clock(),
                 threading.Event())
    made.records = records
    yield made
    logger.removeHandler(records)


def _heartbeat(sysid: int = AUTOPILOT) -> bytes:
    msg = mavlink.MAVLink_heartbeat_message(10, 3, 0, 0, 4, 3)
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)))


def _keep(shell: Shell, node, t: float) -> None:
    shell.clock.t = t
    node.links.vehicle.poll()
    shell.keep_vehicle_link(node, t)


def test_a_vanished_serial_port_is_logged_once_reopened_on_the_backoff_and_logged_back(
        shell, tmp_path: Path) -> None:
    path = tmp_path / "ttyAUTOPILOT"
    master, slave = os.openpty()
    tty.setraw(slave)
    os.symlink(os.ttyname(slave), path)
    ep = ConnectionEndpoint(str(path), 255, 191, autopilot_sysid=AUTOPILOT)
    node = _node(ep)
    try:
        _keep(shell, node, 0.0)
        assert shell.records.events() == [] and shell.notifier.statuses == []
        os.remove(path)
        os.close(master)
        os.close(slave)
        _keep(shell, node, 10.0)
        (lost,) = shell.records.named("vehicle_link_lost")
        assert lost.levelno == logging.WARNING and "read failed" in lost.error
        assert lost.connection == str(path)
        assert shell.notifier.statuses[-1].endswith(
            "vehicle link down 0.0 s (reopening, attempt 1)")
        tried = []
        t = 10.0
        while t < 17.0:                            # the port is gone for 7 s
            t = round(t + 0.05, 2)
            before = len(shell.notifier.statuses)
            _keep(shell, node, t)
            if len(shell.notifier.statuses) > before:
                tried.append(t)
        assert tried == [10.5, 11.5, 13.5, 15.5]
        assert shell.status_line(node, "running").endswith(
            "vehicle link down 7.0 s (reopening, attempt 5)")
        master, slave = os.openpty()
        tty.setraw(slave)
        os.symlink(os.ttyname(slave), path)
        while not shell.records.named("vehicle_link_reopened"):
            t = round(t + 0.05, 2)
            _keep(shell, node, t)
        assert t == 17.5
        (back,) = shell.records.named("vehicle_link_reopened")
        assert back.levelno == logging.INFO
        assert (back.attempts, back.downtime_s) == (5, 7.5)
        assert "No such file" in back.last_error and "read failed" in back.error
        assert "vehicle link" not in shell.notifier.statuses[-1]
        os.write(master, _heartbeat())
        time.sleep(0.05)
        assert [m.get_type() for m in ep.poll()] == ["HEARTBEAT"]
        for k in range(40):
            _keep(shell, node, t + 0.05 * k)
        assert [e for e in shell.records.events() if e.startswith("vehicle_link")] == [
            "vehicle_link_lost", "vehicle_link_reopened"]
    finally:
        ep.close()
        os.close(master)
        os.close(slave)


def test_a_listening_link_repins_after_silence_and_never_while_heard(shell) -> None:
    probe = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    probe.bind(("127.0.0.1", 0))
    port = probe.getsockname()[1]
    probe.close()
    ep = ConnectionEndpoint(f"udpin:127.0.0.1:{port}", 255, 191, autopilot_sysid=AUTOPILOT)
    node = _node(ep)
    telemetry = node.links.telemetry
    here = ("127.0.0.1", port)
    old, new = (socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(2))
    try:
        for s in (old, new):
            s.bind(("127.0.0.1", 0))
        old.sendto(_heartbeat(), here)
        time.sleep(0.05)
        _keep(shell, node, 1.0)
        telemetry.heard_at = 1.0
        (pinned,) = shell.records.named("vehicle_link_pinned")
        assert pinned.autopilot == f"127.0.0.1:{old.getsockname()[1]}"
        assert not hasattr(pinned, "previous")
        t = 1.0
        for _ in range(200):                     # heard every step: the pin holds
            t = round(t + 0.05, 2)
            telemetry.heard_at = t
            _keep(shell, node, t)
        assert shell.records.named("vehicle_link_unpinned") == []
        silent_from = t
        while not shell.records.named("vehicle_link_unpinned"):
            t = round(t + 0.05, 2)
            _keep(shell, node, t)
        assert t - silent_from > shell.cfg.links.vehicle.timeout_s
        assert t - silent_from <= shell.cfg.links.vehicle.timeout_s + 0.06
        (unpinned,) = shell.records.named("vehicle_link_unpinned")
        assert unpinned.autopilot == pinned.autopilot and unpinned.levelno == logging.WARNING
        assert "listening for its autopilot" in shell.notifier.statuses[-1]
        new.sendto(_heartbeat(), here)
        time.sleep(0.05)
        t += 2.0
        _keep(shell, node, t)
        again = shell.records.named("vehicle_link_pinned")[-1]
        assert again.autopilot == f"127.0.0.1:{new.getsockname()[1]}"
        assert again.previous == pinned.autopilot and again.after_s == pytest.approx(2.0)
        assert "vehicle link" not in shell.status_line(node, "running")
    finally:
        ep.close()
        old.close()
        new.close()


def test_links_that_cannot_reopen_are_left_alone(shell) -> None:
    node = _node(MemoryEndpoint())
    shell.keep_vehicle_link(node, 5.0)
    assert shell.records.events() == [] and shell.notifier.statuses == []
