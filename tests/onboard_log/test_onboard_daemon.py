"""A real ``companion ugv`` writes its onboard log to systemd's ``$LOGS_DIRECTORY``: the test
plays its autopilot and its radio over UDP, and the log holds exactly the frames that went each
way on both links, stamped with Unix times."""

from __future__ import annotations

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from companion.link.dialect import hybridswarm as mavlink
from sitl.onboard_read import read_logs

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(60)]

REPO = Path(__file__).resolve().parents[2]
#: how long the daemon runs (s)
RUN_S = 2.5


def _socket() -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.setblocking(False)
    return s


def _drain(sock: socket.socket, into: list[bytes]) -> tuple[str, int] | None:
    """Everything pending on ``sock`` into ``into``; the last sender."""
    sender = None
    while True:
        try:
            data, sender = sock.recvfrom(4096)
        except BlockingIOError:
            return sender
        into.append(data)


def _config(tmp_path: Path, autopilot: int, radio: int) -> Path:
    data = yaml.safe_load((REPO / "configs" / "fleet" / "ugv-2.yaml").read_text())
    data["links"]["vehicle"]["connection"] = f"udpout:127.0.0.1:{autopilot}"
    free = _socket()
    data["links"]["bus"]["bind"] = f"127.0.0.1:{free.getsockname()[1]}"
    free.close()
    data["links"]["bus"]["send_to"] = [f"127.0.0.1:{radio}"]
    data["formation"]["file"] = str(REPO / "configs" / "formation" / "table1.yaml")
    path = tmp_path / "ugv-2.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


def test_the_daemon_logs_both_links_where_systemd_says(tmp_path):
    autopilot, radio = _socket(), _socket()
    logs = tmp_path / "logs"
    env = {**os.environ, "LOGS_DIRECTORY": str(logs)}
    env.pop("STATE_DIRECTORY", None)
    cfg = _config(tmp_path, autopilot.getsockname()[1], radio.getsockname()[1])
    mav = mavlink.MAVLink(None, srcSystem=2, srcComponent=1)
    to_daemon: list[bytes] = []
    from_daemon: list[bytes] = []
    on_bus: list[bytes] = []
    started = time.time()
    proc = subprocess.Popen([sys.executable, "-m", "companion.cli", "ugv", "--config", str(cfg)],
                            cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                            text=True)
    try:
        daemon = None
        deadline = time.monotonic() + 15.0
        while daemon is None and time.monotonic() < deadline:
            daemon = _drain(autopilot, from_daemon)
            _drain(radio, on_bus)
            time.sleep(0.01)
        assert daemon is not None, "the daemon never wrote to its autopilot"
        until = time.monotonic() + RUN_S
        while time.monotonic() < until:
            for msg in (mav.heartbeat_encode(mavlink.MAV_TYPE_GROUND_ROVER,
                                             mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 4),
                        mav.global_position_int_encode(len(to_daemon), 473977420, 85455940,
                                                       488000, 0, 0, 0, 0, 0)):
                frame = bytes(msg.pack(mav))
                autopilot.sendto(frame, daemon)
                to_daemon.append(frame)
            time.sleep(0.1)
            _drain(autopilot, from_daemon)
            _drain(radio, on_bus)
        proc.send_signal(signal.SIGTERM)
        out, err = proc.communicate(timeout=20)
        _drain(autopilot, from_daemon)
        _drain(radio, on_bus)
    finally:
        if proc.poll() is None:
            proc.kill()
        autopilot.close()
        radio.close()
    ended = time.time()
    assert proc.returncode == 0, err[-2000:]
    events = {e["event"]: e for e in map(json.loads, out.splitlines())}
    assert events["onboard_log"]["path"].startswith(str(logs)), events["onboard_log"]
    closed = events["onboard_log_closed"]
    assert closed["failure"] is None and closed["malformed"] == 0 and closed["records"] > 20

    log = read_logs(sorted(logs.glob("onboard-2-*.tlog")))[2]
    frames = [packet for _, packet in log.records]
    assert len(frames) == closed["records"]
    vehicle_in = [f for f in frames if f[5:7] == b"\x02\x01"]
    vehicle_out = [f for f in frames if f[5] == 255]
    bus_out = [f for f in frames if f[5:7] == bytes((2, 191))]
    # what the daemon polled before it stopped is a prefix of what the autopilot sent
    assert vehicle_in and vehicle_in == to_daemon[:len(vehicle_in)]
    assert len(vehicle_in) >= len(to_daemon) - 4
    assert vehicle_out == from_daemon and len(vehicle_out) > 10
    assert bus_out == on_bus and bus_out
    assert len(frames) == len(vehicle_in) + len(vehicle_out) + len(bus_out)
    stamps = [usec / 1e6 for usec, _ in log.records]
    assert started - 1.0 < stamps[0] <= stamps[-1] < ended + 1.0
    assert stamps == sorted(stamps)
