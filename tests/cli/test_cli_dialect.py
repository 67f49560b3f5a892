"""Stock tools read our data: after ``companion dialect install`` (the one documented step),
pymavlink's own ``mavlogdump.py`` decodes every FORMATION of a lockstep run's tlog with the values
the project's decoder reads, and MAVProxy decodes FORMATION on a live UDP link.

The run is four simulated seconds of the field experiment, written by the project's tlog writer
as ``sitl run`` writes it. ``companion dialect install`` writes into this venv's pymavlink, as
the README says to do once per venv; it is idempotent.
"""

from __future__ import annotations

import contextlib
import json
import os
import re
import signal
import socket
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from cli_helpers import BIN, CONFIGS, run

from companion.link.dialect.install import pymavlink_dialect_dir
from sitl.tlog import iter_records, mavlogdump, read_messages

SECONDS = 4.0


@pytest.fixture(scope="module")
def run_tlog(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tlog of a short lockstep run of the field experiment."""
    from sitl.run import judge_lockstep
    from sitl.tlog import TlogWriter
    from sitl.world import SIM_EPOCH_S, load_scenario

    path = tmp_path_factory.mktemp("dialect") / "telemetry.tlog"
    scenario = load_scenario(CONFIGS / "scenarios" / "field-experiment.yaml")
    with TlogWriter(path, epoch_s=SIM_EPOCH_S) as tlog:
        judge_lockstep(scenario, SECONDS, scenario.seed, tap=tlog.write)
    return path


@pytest.fixture(scope="module")
def installed(tmp_path_factory: pytest.TempPathFactory) -> None:
    """The documented step, run as a user would."""
    done = run("companion", "dialect", "install", cwd=tmp_path_factory.mktemp("cwd"))
    assert done.returncode == 0, done.stderr
    assert (pymavlink_dialect_dir() / "hybridswarm.py").is_file()


def test_install_is_idempotent(installed: None, tmp_path: Path) -> None:
    done = run("companion", "dialect", "install", cwd=tmp_path)
    assert done.returncode == 0
    assert done.stdout.count("unchanged ") == 2


def test_mavlogdump_decodes_every_formation_of_a_run(installed: None, run_tlog: Path) -> None:
    ours = [m.to_dict() for _, m in read_messages(run_tlog) if m.get_type() == "FORMATION"]
    assert len(ours) >= 5 * SECONDS - 1  # the alpha broadcasts FORMATION at 5 Hz
    out = mavlogdump(run_tlog, "--dialect", "hybridswarm", "--format", "json",
                     "--types", "FORMATION")
    theirs = [json.loads(line)["data"] for line in out.splitlines()]
    assert len(theirs) == len(ours)
    for mine, stock in zip(ours, theirs, strict=True):
        assert stock == {k: v for k, v in mine.items() if k != "mavpackettype"}
    everything = mavlogdump(run_tlog, "--dialect", "hybridswarm")
    assert "UNKNOWN_" not in everything


class Console:
    """A process's merged output, read by a thread; wait for a pattern with a deadline."""

    def __init__(self, proc: subprocess.Popen[bytes]) -> None:
        self.proc = proc
        self.text = ""
        self.lock = threading.Lock()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        assert self.proc.stdout is not None
        while data := os.read(self.proc.stdout.fileno(), 4096):
            with self.lock:
                self.text += data.decode("utf-8", "replace")

    def found(self, pattern: str) -> re.Match[str] | None:
        with self.lock:
            return re.search(pattern, self.text)


@pytest.mark.e2e
def test_mavproxy_decodes_formation_on_a_live_link(installed: None, run_tlog: Path,
                                                   tmp_path: Path) -> None:
    pytest.importorskip("MAVProxy")
    packets = [p for _, p in iter_records(run_tlog)]
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        probe.bind(("127.0.0.1", 0))
        port = probe.getsockname()[1]
    proc = subprocess.Popen(
        [sys.executable, str(BIN / "mavproxy.py"), "--dialect", "hybridswarm",
         f"--master=udpin:127.0.0.1:{port}", "--no-state", "--nowait", "--default-modules="],
        cwd=tmp_path, stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
        env={**os.environ, "PYTHONUNBUFFERED": "1"}, start_new_session=True)
    console = Console(proc)
    stop = threading.Event()

    def send() -> None:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as out:
            while not stop.is_set():
                for packet in packets[:200]:
                    out.sendto(packet, ("127.0.0.1", port))
                stop.wait(0.2)

    sender = threading.Thread(target=send, daemon=True)
    sender.start()
    try:
        deadline = time.monotonic() + 30.0
        match = None
        while match is None and time.monotonic() < deadline and proc.poll() is None:
            assert proc.stdin is not None
            proc.stdin.write(b"status FORMATION\n")
            proc.stdin.flush()
            time.sleep(1.0)
            match = console.found(r"FORMATION \{[^}]*leader_sysid : 1[^}]*r_star : 7\.0")
        assert match is not None, console.text[-2000:]
        assert "UNKNOWN_46000" not in console.text
    finally:
        stop.set()
        sender.join(timeout=2)
        _stop(proc)


def _stop(proc: subprocess.Popen[bytes]) -> None:
    """End MAVProxy's session (it takes its time over SIGTERM; its shutdown is not tested)."""
    for sig, grace in ((signal.SIGTERM, 1.0), (signal.SIGKILL, 5.0)):
        if proc.poll() is not None:
            return
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        with contextlib.suppress(subprocess.TimeoutExpired):
            proc.wait(timeout=grace)
