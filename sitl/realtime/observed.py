"""A companion daemon with an observer: what the lockstep world reads off a node, logged.

    python -m sitl.realtime.observed uav --observe FILE --config uav.yaml [daemon options]

After every recording tick the lockstep world reads each node's own position estimate
(``node.own``, NaN while not valid) and a helicopter's hover target (``node.last_output.target``)
(``sitl.world.World.record_unit``); a real daemon keeps both to itself. This runs the very
daemon ``companion uav`` (or ``ugv``) runs, :func:`companion.daemons.shell.run_daemon` with the
daemon's own :class:`~companion.daemons.shell.DaemonSpec` (config check, links, loop, watchdog,
safe exit), only with each node it builds wrapped in :class:`Observed`: after a step both are
written to ``FILE`` as a JSON line ``{"t": <time.monotonic()>, "own": [x, y, z] | null,
"target": [x, y, z] | null}``, at most every :data:`EVERY_S` seconds. Nothing the node does
changes: the wrapper only reads ``own`` and ``last_output`` after the step. :func:`read_observed`
reads the file back.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["EVERY_S", "Observed", "main", "read_observed"]

#: the shortest interval between two logged targets (s): twice the lockstep recording rate
EVERY_S = 0.05


class Observed:
    """A node that logs its target after each step; everything else is the node's own."""

    def __init__(self, node: Any, out: TextIO) -> None:
        self.__dict__["_node"] = node
        self.__dict__["_out"] = out
        self.__dict__["_next"] = 0.0

    def _log(self) -> None:
        now = time.monotonic()
        if now < self._next:
            return
        self.__dict__["_next"] = now + EVERY_S
        node = self._node
        own = getattr(node, "own", None)
        position = [round(float(v), 4) for v in own.position] if own is not None and \
            own.valid else None
        target = getattr(getattr(node, "last_output", None), "target", None)
        aim = [round(float(target.x), 4), round(float(target.y), 4),
               round(float(target.z), 4)] if target is not None else None
        self._out.write(json.dumps({"t": round(now, 6), "own": position, "target": aim},
                                   separators=(",", ":")) + "\n")
        self._out.flush()

    def step(self, now: float) -> Any:
        out = self._node.step(now)
        self._log()
        return out

    def land_step(self, now: float) -> Any:
        out = self._node.land_step(now)
        self._log()
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self._node, name)

    def __setattr__(self, name: str, value: Any) -> None:
        setattr(self._node, name, value)


def read_observed(path: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(times, own, targets)`` of an observer file: monotonic seconds (T,), the own position
    and the target, ENU (T, 3) each, NaN where the node had none; a line cut short is skipped."""
    times, own, aim = [], [], []
    text = Path(path).read_text(encoding="utf-8") if Path(path).exists() else ""
    for line in text.splitlines():
        try:
            entry = json.loads(line)
        except json.JSONDecodeError:
            continue
        times.append(float(entry["t"]))
        own.append(entry["own"] if entry.get("own") is not None else [np.nan] * 3)
        aim.append(entry["target"] if entry.get("target") is not None else [np.nan] * 3)
    return (np.asarray(times, float), np.asarray(own, float).reshape(-1, 3),
            np.asarray(aim, float).reshape(-1, 3))


def main(argv: list[str] | None = None) -> int:
    """``KIND --observe FILE`` then the daemon's own options."""
    from companion.daemons import uav, ugv

    args = list(sys.argv[1:] if argv is None else argv)
    specs = {"uav": uav.SPEC, "ugv": ugv.SPEC}
    if len(args) < 3 or args[0] not in specs or args[1] != "--observe":
        print("usage: python -m sitl.realtime.observed uav|ugv --observe FILE --config FILE ...",
              file=sys.stderr)
        return 2
    spec = specs[args[0]]
    path = Path(args[2])
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", encoding="utf-8") as out:
        def make_node(cfg: Any, vehicle: Any, bus: Any, wall_clock: Any) -> Any:
            return Observed(spec.make_node(cfg, vehicle, bus, wall_clock), out)

        return run_observed(dataclasses.replace(spec, make_node=make_node), args[3:])


def run_observed(spec: Any, argv: list[str]) -> int:
    """:func:`companion.daemons.shell.run_daemon` with ``spec``."""
    from companion.daemons.shell import run_daemon

    return int(run_daemon(spec, argv))


if __name__ == "__main__":
    sys.exit(main())
