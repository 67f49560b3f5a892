"""MAVProxy as a real process for the tests: its console read by a thread with deadlines, and
a simulated vehicle and MAVProxy started in sessions of their own (stopping one reaches whatever
it forked, and only that)."""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest


class Console:
    """A process's merged stdout/stderr, collected by a thread; wait for a regex with a deadline.

    Raw reads, not lines: MAVProxy's prompt (``MANUAL> ``) has no newline.
    """

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.text = ""
        self.cond = threading.Condition()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        fd = self.proc.stdout.fileno()
        while True:
            data = os.read(fd, 4096)
            if not data:
                break
            with self.cond:
                self.text += data.decode("utf-8", "replace")
                self.cond.notify_all()
        with self.cond:
            self.cond.notify_all()

    def mark(self) -> int:
        with self.cond:
            return len(self.text)

    def send(self, line: str) -> int:
        """Type ``line``; the position in the output from which its answer is looked for."""
        pos = self.mark()
        self.proc.stdin.write((line + "\n").encode())
        self.proc.stdin.flush()
        return pos

    def wait(self, pattern: str, since: int = 0, timeout: float = 5.0) -> re.Match:
        """First match of ``pattern`` in the output from ``since``; fails after ``timeout`` s."""
        rx = re.compile(pattern, re.MULTILINE)
        end = time.monotonic() + timeout
        with self.cond:
            while True:
                m = rx.search(self.text, since)
                if m is not None:
                    return m
                left = end - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self.thread.is_alive()):
                    pytest.fail(f"MAVProxy never printed /{pattern}/ within {timeout} s; "
                                f"its output from there:\n{self.text[since:][-3000:]}")
                self.cond.wait(min(left, 0.2))

    def ask(self, line: str, pattern: str, timeout: float = 5.0) -> re.Match:
        return self.wait(pattern, self.send(line), timeout)


def start(cmd: list[str], cwd: Path, env: dict[str, str], **kw) -> subprocess.Popen:
    # A session of its own: stopping it reaches whatever it forked, and only that.
    return subprocess.Popen(cmd, cwd=cwd, env=env, start_new_session=True, **kw)


def stop(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue




def start_mavproxy(port: int, tmp_path: Path, env: dict[str, str]) -> subprocess.Popen:
    """MAVProxy listening on ``udpin:127.0.0.1:port``, its state and tlog under ``tmp_path``,
    stdin a pipe and stdout merged (read it with :class:`Console`)."""
    return start([sys.executable, "-m", "MAVProxy.mavproxy", f"--master=udpin:127.0.0.1:{port}",
                  f"--state-basedir={tmp_path}", f"--logfile={tmp_path / 'mav.tlog'}"],
                 tmp_path, env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                 stderr=subprocess.STDOUT)
