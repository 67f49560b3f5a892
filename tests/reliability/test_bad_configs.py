"""Broken configs against the real commands: each fails before anything is opened.

tests/config/ checks the loader's messages; here every kind of problem goes through the installed
entry points as a process: ``companion check FILE`` must exit 2 and print ``file:line: field:``
for it, and ``companion ugv --config FILE`` must exit 2 with the same line on stderr, having
opened nothing: no datagram reaches its vehicle port or its bus destination. A control run of the
unbroken template passes ``companion check`` and makes the daemon talk to both ports, so the
"nothing opened" check can fail.

Duplicate system ids are a property of a fleet, not of one file: ``companion check`` finds them
across files (exit 2, naming the second file); a daemon sees only its own file and cannot.
"""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from dataclasses import dataclass
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
FORMATION = REPO / "configs" / "formation" / "table1.yaml"

TEMPLATE = """\
kind: ugv
role: beta
vehicle: {{sysid: 2, name: ugv-2}}
field:
  origin: {{lat: 47.397742, lon: 8.545594, alt: 488.0}}
links:
  vehicle:
    connection: udpout:127.0.0.1:{vehicle_port}
  bus:
    bind: 127.0.0.1:{bus_port}
    send_to: [127.0.0.1:{radio_port}]
    signing:
      key_file: {key_file}
      link_id: 2
loop_rate_hz: 20
leader: {{sysid: 1, timeout_s: 1.0}}
formation: {{file: {formation}}}
drive:
  wheelbase_m: 0.335
  max_speed_mps: 3.0
failsafe:
  gps_max_jump_m: 5.0
  peer_timeout_s: 1.0
"""

# name -> (replace this, with that, line, field, part of the message); the world-readable key
# file changes no text, only the key file's mode
CASES: dict[str, tuple[str, str, int, str, str]] = {
    "missing-field": ("    connection: udpout:", "    connectio: udpout:", 7,
                      "links.vehicle.connection", "required field is missing"),
    "wrong-type": ("loop_rate_hz: 20", "loop_rate_hz: fast", 15, "loop_rate_hz",
                   "must be a number"),
    "out-of-range": ("leader: {sysid: 1, timeout_s: 1.0}", "leader: {sysid: 1, timeout_s: -1}", 16,
                     "leader.timeout_s", "must be > 0 (got -1)"),
    "out-of-range-sysid": ("vehicle: {sysid: 2,", "vehicle: {sysid: 300,", 3, "vehicle.sysid",
                           "must be <= 255"),
    "unknown-key": ("  max_speed_mps: 3.0", "  max_sped_mps: 3.0", 20, "drive.max_sped_mps",
                    "unknown key 'max_sped_mps' (did you mean 'max_speed_mps'?)"),
    "missing-key-file": ("      key_file: ", "      key_file: /nonexistent/", 13,
                         "links.bus.signing.key_file", "file not found"),
    "world-readable-key-file": ("", "", 13, "links.bus.signing.key_file",
                                "accessible by group or others (mode 0644)"),
}


def _ports(n: int) -> tuple[list[socket.socket], list[int]]:
    socks = []
    for _ in range(n):
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.setblocking(False)
        socks.append(s)
    return socks, [s.getsockname()[1] for s in socks]


def _write(tmp: Path, name: str, vehicle_port: int, radio_port: int, bus_port: int) -> Path:
    key = tmp / "fleet.key"
    key.write_text(bytes(range(32)).hex() + "\n")
    key.chmod(0o600)
    text = TEMPLATE.format(vehicle_port=vehicle_port, bus_port=bus_port, radio_port=radio_port,
                           key_file=key, formation=FORMATION)
    if name in CASES and CASES[name][0]:
        old, new = CASES[name][:2]
        assert text.count(old) == 1, name
        text = text.replace(old, new)
    if name == "world-readable-key-file":
        key.chmod(0o644)
    path = tmp / f"{name}.yaml"
    path.write_text(text)
    return path


def _received(socks: list[socket.socket]) -> int:
    count = 0
    for s in socks:
        while True:
            try:
                s.recv(4096)
            except BlockingIOError:
                break
            count += 1
    return count


def _run(argv: list[str], timeout: float = 30.0) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion.cli", *argv], capture_output=True,
                          text=True, timeout=timeout, cwd=REPO, stdin=subprocess.DEVNULL)


@dataclass
class Refusal:
    """One case's ``companion check`` and ``companion ugv`` runs: (exit status, stdout, stderr)
    each, and how many datagrams reached the daemon's vehicle port and bus destination."""

    path: Path
    check: tuple[int, str, str]
    daemon: tuple[int, str, str]
    received: int


def _start(argv: list[str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "companion.cli", *argv], stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True, stdin=subprocess.DEVNULL, cwd=REPO,
                            start_new_session=True)


def _finish(proc: subprocess.Popen[str]) -> tuple[int, str, str]:
    try:
        out, err = proc.communicate(timeout=60)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        out, err = proc.communicate(timeout=5)
    return proc.returncode, out, err


@pytest.fixture(scope="module")
def refused(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Refusal]:
    """Every case run at once (each command is a Python start-up; in parallel the table takes
    seconds)."""
    started = {}
    for name in CASES:
        socks, (vehicle_port, radio_port, bus_port) = _ports(3)
        socks[2].close()
        path = _write(tmp_path_factory.mktemp(name), name, vehicle_port, radio_port, bus_port)
        started[name] = (path, socks[:2], _start(["check", str(path)]),
                         _start(["ugv", "--config", str(path)]))
    out = {}
    try:
        for name, (path, _, check, daemon) in started.items():
            out[name] = Refusal(path, _finish(check), _finish(daemon), 0)
        time.sleep(0.2)
        for name, (_, socks, _, _) in started.items():
            out[name].received = _received(socks)
    finally:
        for _, socks, *_ in started.values():
            for sock in socks:
                sock.close()
    return out


@pytest.mark.parametrize("name", sorted(CASES))
def test_check_and_daemon_refuse(refused: dict[str, Refusal], name: str) -> None:
    run = refused[name]
    _, _, line, field, text = CASES[name]
    expected = f"{run.path.name}:{line}: {field}: "

    code, out, err = run.check
    assert code == 2, (out, err)
    (hit,) = [row for row in (out + err).splitlines() if expected in row]
    assert text in hit, out + err

    code, out, err = run.daemon
    assert code == 2, (out, err)
    (hit,) = [row for row in err.splitlines() if expected in row]
    assert text in hit, err
    assert "refusing to start" in err
    assert out == "", out
    assert run.received == 0


def test_control_template_is_valid_and_the_daemon_talks(tmp_path: Path) -> None:
    socks, (vehicle_port, radio_port, bus_port) = _ports(3)
    socks[2].close()
    path = _write(tmp_path, "valid", vehicle_port, radio_port, bus_port)
    try:
        check = _run(["check", str(path)])
        assert check.returncode == 0, check
        proc = subprocess.Popen([sys.executable, "-m", "companion.cli", "ugv", "--config",
                                 str(path)], stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                                stdin=subprocess.DEVNULL, cwd=REPO, start_new_session=True)
        try:
            got = [0, 0]
            end = time.monotonic() + 15.0
            while time.monotonic() < end and not all(got):
                for k in (0, 1):
                    got[k] += _received([socks[k]])
                time.sleep(0.05)
        finally:
            proc.send_signal(signal.SIGTERM)
            try:
                status = proc.wait(timeout=15.0)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                status = proc.wait(timeout=5.0)
        assert all(got), got
        assert status == 0, proc.stderr.read() if proc.stderr else ""
    finally:
        for s in socks:
            s.close()


def test_check_finds_duplicate_system_ids_across_files(tmp_path: Path) -> None:
    a = _write(tmp_path, "valid", 14552, 14600, 14602)
    b = tmp_path / "other.yaml"
    b.write_text(a.read_text().replace("name: ugv-2", "name: ugv-b"))
    check = _run(["check", str(a), str(b)])
    assert check.returncode == 2, check
    out = check.stdout + check.stderr
    assert "other.yaml:3: vehicle.sysid: system id 2 is also used by" in out, out
    assert f"{a.name}:3" in out
