"""sd_notify against a real AF_UNIX datagram socket: READY, WATCHDOG, STOPPING, STATUS."""

from __future__ import annotations

import os
import socket
import uuid

import pytest

from companion.daemons.sdnotify import SdNotifier, notify


@pytest.fixture
def manager(tmp_path):
    """A datagram socket standing in for systemd's notify socket."""
    path = tmp_path / "notify.sock"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind(str(path))
    sock.settimeout(2.0)
    yield str(path), sock
    sock.close()


def test_ready_watchdog_stopping_status(manager):
    path, sock = manager
    n = SdNotifier({"NOTIFY_SOCKET": path, "WATCHDOG_USEC": "2000000"})
    assert n.enabled and n.watchdog_interval == pytest.approx(1.0)
    assert n.ready(status="following leader 1")
    assert sock.recv(4096) == b"READY=1\nSTATUS=following leader 1\n"
    assert n.watchdog()
    assert sock.recv(4096) == b"WATCHDOG=1\n"
    assert n.status("leader lost\nstopped")
    assert sock.recv(4096) == b"STATUS=leader lost stopped\n"
    assert n.extend_timeout(30)
    assert sock.recv(4096) == b"EXTEND_TIMEOUT_USEC=30000000\n"
    assert n.stopping()
    assert sock.recv(4096) == b"STOPPING=1\n"
    assert n.sent == 5 and n.errors == 0
    n.close()


def test_abstract_namespace_socket():
    name = f"companion-test-{uuid.uuid4().hex}"
    sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
    sock.bind("\0" + name)
    sock.settimeout(2.0)
    try:
        n = SdNotifier({"NOTIFY_SOCKET": "@" + name})
        assert n.ready()
        assert sock.recv(4096) == b"READY=1\n"
        n.close()
    finally:
        sock.close()


def test_no_socket_is_a_no_op():
    n = SdNotifier({})
    assert not n.enabled and n.watchdog_interval is None
    assert not n.ready() and not n.watchdog() and not n.stopping()
    assert n.sent == 0 and n.errors == 0


def test_missing_socket_is_counted_not_raised(tmp_path):
    n = SdNotifier({"NOTIFY_SOCKET": str(tmp_path / "gone.sock")})
    assert not n.ready()
    assert n.errors == 1


def test_watchdog_for_another_pid_is_ignored():
    other = str(os.getpid() + 1)
    n = SdNotifier({"NOTIFY_SOCKET": "/x", "WATCHDOG_USEC": "1000", "WATCHDOG_PID": other})
    assert n.watchdog_interval is None
    assert SdNotifier({"WATCHDOG_USEC": "junk"}).watchdog_interval is None
    mine = SdNotifier({"WATCHDOG_USEC": "500000", "WATCHDOG_PID": str(os.getpid())})
    assert mine.watchdog_interval == pytest.approx(0.25)


def test_module_level_notify(manager, monkeypatch):
    path, sock = manager
    monkeypatch.setenv("NOTIFY_SOCKET", path)
    assert notify("READY=1", STATUS="up")
    assert sock.recv(4096) == b"READY=1\nSTATUS=up\n"
