"""Running the installed commands as a user would: the venv's console scripts in a subprocess."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]
CONFIGS = REPO / "configs"


def run(command: str, *args: str | Path, cwd: Path, timeout: float = 60.0,
        bin_dir: Path = BIN) -> subprocess.CompletedProcess[str]:
    """Run ``bin_dir/command args...`` in ``cwd``; capture text output, never raise on status."""
    return subprocess.run([str(bin_dir / command), *map(str, args)], cwd=cwd, text=True,
                          capture_output=True, timeout=timeout, check=False)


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
