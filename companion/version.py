"""The installed version, for ``companion --version`` and ``sitl --version``.

Read from the distribution's metadata (``importlib.metadata``), so it is the version pip
installed, not a constant to keep in step with pyproject.toml.
"""

from __future__ import annotations

import importlib.metadata
import sys
from typing import TextIO

DISTRIBUTION = "hybrid-swarm"


def version() -> str:
    """The installed version of the distribution, or ``unknown`` when it is not installed (a
    source tree on ``sys.path``)."""
    try:
        return importlib.metadata.version(DISTRIBUTION)
    except importlib.metadata.PackageNotFoundError:
        return "unknown"


def print_version(prog: str, out: TextIO | None = None) -> int:
    """Print ``PROG (hybrid-swarm) VERSION``; return exit status 0."""
    print(f"{prog} ({DISTRIBUTION}) {version()}", file=out or sys.stdout)
    return 0
