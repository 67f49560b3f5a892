"""Child processes of a real-time run: free loopback ports, managed processes, sd_notify.

:func:`free_udp_ports` picks UDP ports on 127.0.0.1 that were free a moment ago;
:class:`ManagedProcess` runs a child in its own session with stdout and stderr in files of the
work directory and always ends it (SIGTERM, then SIGKILL of the session after a bounded wait);
:class:`NotifyListener` stands in for systemd's notify socket, so a daemon's READY, WATCHDOG and
STOPPING are seen as systemd would see them. Every wait has a timeout.
"""

from __future__ import annotations

import contextlib
import json
import os
import random
import signal
import socket
import subprocess
import time
import uuid
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

__all__ = ["LOOPBACK", "WATCHDOG_USEC", "ManagedProcess", "NotifyListener", "free_udp_ports"]

LOOPBACK = "127.0.0.1"
#: ``WATCHDOG_USEC`` handed to the daemons (as the units' WatchdogSec=5s)
WATCHDOG_USEC = 5_000_000


#: where :func:`free_udp_ports` picks: below Linux's default ephemeral range (32768-60999,
#: net.ipv4.ip_local_port_range), so no process's own unbound socket is given one of them
#: between the pick and the daemon's bind (an ephemeral port taken there failed the real-time
#: fleet's start with EADDRINUSE while the test suite ran beside it)
PICK_RANGE = (20000, 32768)


def free_udp_ports(count: int, rng: random.Random | None = None) -> list[int]:
    """``count`` distinct UDP ports on 127.0.0.1 that were free a moment ago, drawn at random
    from :data:`PICK_RANGE` (each checked by binding it)."""
    rng = rng or random.Random()
    ports: list[int] = []
    low, high = PICK_RANGE
    for _ in range(50 * count):
        if len(ports) == count:
            break
        port = rng.randrange(low, high)
        if port in ports:
            continue
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            try:
                s.bind((LOOPBACK, port))
            except OSError:
                continue
        ports.append(port)
    if len(ports) < count:
        raise RuntimeError(f"found {len(ports)} free UDP ports of {count} in {PICK_RANGE}")
    return ports


class ManagedProcess:
    """A child process in its own session, stdout and stderr in files of the work directory."""

    def __init__(self, name: str, argv: list[str], workdir: Path,
                 env: Mapping[str, str] | None = None) -> None:
        self.name = name
        self.argv = argv
        self.stdout_path = workdir / f"{name}.out"
        self.stderr_path = workdir / f"{name}.err"
        full_env = dict(os.environ)
        full_env["PYTHONUNBUFFERED"] = "1"
        full_env.update(env or {})
        with open(self.stdout_path, "wb") as out, open(self.stderr_path, "wb") as err:
            self.popen = subprocess.Popen(argv, stdout=out, stderr=err, stdin=subprocess.DEVNULL,
                                          env=full_env, start_new_session=True)

    @property
    def pid(self) -> int:
        return self.popen.pid

    def alive(self) -> bool:
        return self.popen.poll() is None

    def signal(self, sig: int) -> None:
        if self.alive():
            self.popen.send_signal(sig)

    def wait(self, timeout: float) -> int | None:
        """The exit status, or ``None`` if still running after ``timeout`` seconds."""
        try:
            return self.popen.wait(timeout=max(0.0, timeout))
        except subprocess.TimeoutExpired:
            return None

    def stop(self, timeout: float = 5.0) -> int | None:
        """SIGTERM, then SIGKILL (the whole session) if it has not ended within ``timeout``."""
        if self.alive():
            self.signal(signal.SIGTERM)
            if self.wait(timeout) is None:
                with contextlib.suppress(ProcessLookupError):
                    os.killpg(self.popen.pid, signal.SIGKILL)
                self.wait(5.0)
        return self.popen.returncode

    def stdout(self) -> str:
        return self.stdout_path.read_text(encoding="utf-8", errors="replace")

    def stderr(self) -> str:
        return self.stderr_path.read_text(encoding="utf-8", errors="replace")

    def json_events(self) -> list[dict[str, Any]]:
        """The JSON lines of stdout (a daemon's structured log)."""
        events = []
        for line in self.stdout().splitlines():
            line = line.strip()
            if line.startswith("{"):
                try:
                    events.append(json.loads(line))
                except json.JSONDecodeError:
                    continue
        return events

    def wait_for_output(self, predicate: Callable[[str], bool], timeout: float) -> bool:
        """Wait until ``predicate(stdout)`` holds; false on timeout or if the process ended."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if predicate(self.stdout()):
                return True
            if not self.alive():
                return predicate(self.stdout())
            time.sleep(0.05)
        return False


class NotifyListener:
    """An abstract-namespace datagram socket standing in for systemd's notify socket."""

    def __init__(self) -> None:
        self.name = f"@sitl-notify-{uuid.uuid4().hex}"
        self.sock = socket.socket(socket.AF_UNIX, socket.SOCK_DGRAM)
        self.sock.bind("\0" + self.name[1:])
        self.sock.setblocking(False)
        self.messages: list[tuple[float, str]] = []

    def env(self) -> dict[str, str]:
        return {"NOTIFY_SOCKET": self.name, "WATCHDOG_USEC": str(WATCHDOG_USEC)}

    def drain(self, now: float) -> None:
        while True:
            try:
                data = self.sock.recv(4096)
            except (BlockingIOError, InterruptedError):
                return
            except OSError:
                return
            for line in data.decode("utf-8", errors="replace").splitlines():
                self.messages.append((now, line))

    def lines(self, prefix: str) -> list[tuple[float, str]]:
        return [(t, line) for t, line in self.messages if line.startswith(prefix)]

    def close(self) -> None:
        self.sock.close()
