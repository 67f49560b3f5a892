"""The lockstep world's onboard logs: each companion writes the tlog its daemon would write.

A daemon logs both of its links (:mod:`companion.daemons.onboard_log`); in the lockstep world
the same :class:`~companion.daemons.onboard_log.OnboardLog` is attached to the same node's
links (in-memory endpoints carrying the real bytes), stamped on the world's simulated clock
with simulated time zero at :data:`sitl.world.SIM_EPOCH_S`, and written in place (no thread:
the world stays deterministic and can fork). Each unit's caps are its config's
``logging.onboard``; the directory is the run's (``sitl run --onboard-logs`` gives
``out/<run>/onboard/``), so ``sitl report out/<run>/onboard/*.tlog`` reads what the vehicles
would have kept (docs/onboard-logs.md). Logging only copies bytes: the run, its trace and its
report are the same with or without it.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any

from companion.config.common import MB
from companion.daemons.logs import EventLog
from companion.daemons.onboard_log import NAME, OnboardLog, TlogParts, start_stamp

__all__ = ["close_world_logs", "open_world_logs", "world_logs"]


def open_world_logs(world: Any, directory: str | Path) -> list[OnboardLog]:
    """Attach an onboard log to every companion of ``world`` (a :class:`sitl.world.World`
    before it runs) whose config enables one; onboard logs already in ``directory`` (a previous
    run's) are removed first."""
    from sitl.world import SIM_EPOCH_S

    out = Path(directory)
    out.mkdir(parents=True, exist_ok=True)
    for old in out.iterdir():
        if NAME.match(old.name) and old.is_file():
            old.unlink()
    log = EventLog("sitl.onboard")
    logs = []
    now = world.clock.now()
    for unit in world.units.values():
        onboard = unit.cfg.logging.onboard
        if not onboard.enabled:
            continue
        parts = TlogParts(out, unit.sysid, start_stamp(SIM_EPOCH_S + now),
                          int(onboard.max_file_mb * MB), int(onboard.max_total_mb * MB))
        onboard_log = OnboardLog(parts, world.clock, SIM_EPOCH_S, log, threaded=False)
        onboard_log.attach(unit.node.links)
        logs.append(onboard_log)
    return logs


def close_world_logs(logs: list[OnboardLog]) -> list[Path]:
    """Close the logs; the paths of every part they wrote, in order."""
    paths = []
    for onboard_log in logs:
        onboard_log.close()
        parts = onboard_log.parts
        paths.extend(sorted(parts.directory.glob(f"onboard-{parts.sysid}-*.tlog")))
    return paths


@contextmanager
def world_logs(world: Any, directory: str | Path | None) -> Iterator[list[OnboardLog]]:
    """:func:`open_world_logs` around a run, closed however it ends; nothing when
    ``directory`` is None."""
    logs = [] if directory is None else open_world_logs(world, directory)
    try:
        yield logs
    finally:
        close_world_logs(logs)
