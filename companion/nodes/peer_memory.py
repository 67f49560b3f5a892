"""The neighbours a UGV daemon last saw, kept on disk so a restarted daemon still avoids them.

A truck avoids a neighbour that fell silent where it was last seen, for ``failsafe.peer_memory_s``
(:class:`companion.ugv.core.UgvCore`; a daemon that died leaves its truck standing where it
was). That memory lived in the process: a daemon killed and restarted by systemd knew nothing
of a neighbour whose own daemon had died meanwhile, and drove into it. :class:`PeerMemoryFile`
writes the core's remembered neighbours (``UgvCore.remembered_peers``) to a small JSON file at
most every ``period_s`` of wall time, atomically (a temporary file renamed over the old one), and
gives them back at start with their ages grown by the wall time since the save, dropping those
past ``peer_memory_s`` and all of them when the field origin changed. Under systemd the file is
in ``$STATE_DIRECTORY`` (:func:`default_path`); elsewhere there is none.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Mapping
from pathlib import Path

#: one remembered neighbour: system id, ENU x, y (m), reported accuracy (m), age (s)
PeerRow = tuple[int, float, float, float, float]


def default_path(sysid: int, env: Mapping[str, str]) -> Path | None:
    """``$STATE_DIRECTORY/peers-<sysid>.json`` under systemd, else None."""
    state = env.get("STATE_DIRECTORY")
    if not state:
        return None
    return Path(state.split(":")[0]) / f"peers-{sysid}.json"


class PeerMemoryFile:
    """Load and save one daemon's remembered neighbours (module docstring).

    ``origin``: the field origin ``(lat, lon, alt)`` the ENU positions are relative to.
    Errors reading or writing are counted in :attr:`errors` and never raised: the memory is a
    help, and a truck without it still stops for its own reasons.
    """

    def __init__(self, path: str | os.PathLike[str], origin: tuple[float, float, float],
                 period_s: float = 1.0) -> None:
        if not period_s > 0:
            raise ValueError(f"period_s must be > 0, got {period_s}")
        self.path = Path(path)
        self.origin = [float(v) for v in origin]
        self.period_s = float(period_s)
        self.errors = 0
        self._next_save: float | None = None

    def load(self, wall_now: float, max_age_s: float) -> list[PeerRow]:
        """The neighbours saved, aged to ``wall_now``; none older than ``max_age_s``."""
        try:
            doc = json.loads(self.path.read_text(encoding="utf-8"))
        except FileNotFoundError:
            return []
        except (OSError, ValueError):
            self.errors += 1
            return []
        try:
            if [float(v) for v in doc["origin"]] != self.origin:
                return []
            since = max(0.0, wall_now - float(doc["saved"]))
            rows = []
            for sid, x, y, acc, age in doc["peers"]:
                h_acc = math.nan if acc is None else float(acc)
                row = (int(sid), float(x), float(y), h_acc, float(age) + since)
                if all(math.isfinite(v) for v in row[1:3] + row[4:]) and row[4] <= max_age_s:
                    rows.append(row)
        except (KeyError, TypeError, ValueError):
            self.errors += 1
            return []
        return rows

    def save_due(self, wall_now: float) -> bool:
        """Whether a save is due at ``wall_now`` (the first call is)."""
        return self._next_save is None or wall_now >= self._next_save

    def save(self, rows: list[PeerRow], wall_now: float) -> None:
        """Write ``rows`` as seen at ``wall_now``."""
        self._next_save = wall_now + self.period_s
        doc = {"saved": wall_now, "origin": self.origin,
               "peers": [[sid, x, y, acc if math.isfinite(acc) else None, age]
                         for sid, x, y, acc, age in rows]}
        tmp = self.path.with_name(f".{self.path.name}.{os.getpid()}.tmp")
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            tmp.write_text(json.dumps(doc), encoding="utf-8")
            os.replace(tmp, self.path)
        except OSError:
            self.errors += 1
