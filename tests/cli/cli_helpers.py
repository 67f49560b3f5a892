"""Running the installed commands as a user would: the venv's console scripts in a subprocess."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs"


def run(command: str, *args: str | Path, cwd: Path, timeout: float = 60.0,
        bin_dir: Path = BIN) -> subprocess.CompletedProcess[str]:
    """Run ``bin_dir/command args...`` in ``cwd``; capture text output, never raise on status.

    The command runs in a session of its own: on ``timeout`` the whole process group is
    killed (a ``sitl run --realtime`` that started its fleet leaves no vehicle or daemon
    behind) and :class:`subprocess.TimeoutExpired` is raised."""
    with subprocess.Popen([str(bin_dir / command), *map(str, args)], cwd=cwd, text=True,
                          stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                          start_new_session=True) as proc:
        try:
            out, err = proc.communicate(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.communicate()
            raise
    return subprocess.CompletedProcess(proc.args, proc.returncode, out, err)


def replace_line(path: Path, old: str, new: str) -> int:
    """Replace the one line of ``path`` holding ``old`` by ``new`` (same indentation); return
    its 1-based number."""
    lines = path.read_text().splitlines(keepends=True)
    found = [i for i, line in enumerate(lines) if old in line]
    assert len(found) == 1, f"{old!r} is on {len(found)} lines of {path}"
    index = found[0]
    indent = lines[index][: len(lines[index]) - len(lines[index].lstrip())]
    lines[index] = f"{indent}{new}\n"
    path.write_text("".join(lines))
    return index + 1
