"""A Dask distributed cluster on this machine's loopback, started as a user starts one.

``dask scheduler`` (a free port, no dashboard) and ``workers`` ``dask worker`` processes of one
thread each, the commands of the running interpreter's environment, their logs in a work
directory; what ``sitl sweep --scheduler`` is pointed at in the campaign benchmark and the
sweep tests. A cluster of more machines is started the same way by hand (docs/robustness.md).
"""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

__all__ = ["loopback_cluster"]


@contextlib.contextmanager
def loopback_cluster(workers: int, workdir: Path) -> Iterator[str]:
    """``dask scheduler`` and ``workers`` ``dask worker`` processes (one thread each) on
    127.0.0.1, the venv's own commands; yields the scheduler's address, stops them after."""
    from distributed import Client

    dask = shutil.which("dask", path=str(Path(sys.executable).parent)) or shutil.which("dask")
    if dask is None:
        raise RuntimeError("the dask command (dask[distributed]) is not installed")
    env = {**os.environ, "DASK_LOGGING__DISTRIBUTED": "warning"}
    sched_file = workdir / "scheduler.json"
    procs: list[subprocess.Popen] = []

    def start(args: list[str], log: str) -> None:
        procs.append(subprocess.Popen([dask, *args], stdout=(workdir / log).open("w"),
                                      stderr=subprocess.STDOUT, env=env, cwd=workdir))

    try:
        start(["scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
               "--scheduler-file", str(sched_file)], "scheduler.log")
        deadline = time.monotonic() + 60
        address = None
        while address is None and time.monotonic() < deadline:
            try:
                address = json.loads(sched_file.read_text())["address"]
            except (OSError, ValueError, KeyError):
                time.sleep(0.2)
        if address is None:
            raise RuntimeError("dask scheduler did not start: "
                               + (workdir / "scheduler.log").read_text()[-2000:])
        for k in range(workers):
            start(["worker", "--scheduler-file", str(sched_file), "--nthreads", "1",
                   "--no-nanny", "--no-dashboard", "--host", "127.0.0.1"], f"worker{k}.log")
        with Client(address, timeout="30s") as client:
            client.wait_for_workers(workers, timeout=60)
        yield address
    finally:
        for proc in reversed(procs):
            proc.terminate()
        for proc in procs:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                proc.kill()
