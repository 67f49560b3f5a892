"""Timing, rows and the results file shared by every benchmark group."""

from __future__ import annotations

import contextlib
import gc
import json
import math
import os
import platform
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from datetime import UTC, datetime
from pathlib import Path
from typing import Any

import numpy as np

ROW_KEYS = ("name", "unit", "median", "p99", "baseline", "baseline_median", "ratio", "target",
            "met")


@dataclass
class Row:
    """One line of the table; ``ratio`` is ``baseline_median / median`` (how many times faster
    than the baseline) when both are known."""

    name: str
    unit: str
    median: float | None
    p99: float | None = None
    baseline: str | None = None
    baseline_median: float | None = None
    target: str | None = None
    met: bool | None = None
    ratio: float | None = field(default=None)

    def __post_init__(self) -> None:
        if self.ratio is None and self.baseline_median is not None and self.median:
            self.ratio = self.baseline_median / self.median

    def as_dict(self) -> dict[str, Any]:
        """The JSON row: exactly :data:`ROW_KEYS`, ``None`` where a field does not apply."""
        return {k: _clean(getattr(self, k)) for k in ROW_KEYS}


def _clean(value: Any) -> Any:
    if isinstance(value, float | np.floating):
        v = float(value)
        return None if not math.isfinite(v) else float(f"{v:.6g}")
    if isinstance(value, np.bool_):
        return bool(value)
    return value


@dataclass
class Context:
    """What a group is asked to do: ``quick`` shortens every measurement."""

    quick: bool = False
    tables: dict[str, Any] = field(default_factory=dict)
    notes: list[str] = field(default_factory=list)

    def pick(self, full: Any, quick: Any) -> Any:
        """``quick`` in a quick run, else ``full``."""
        return quick if self.quick else full


def time_calls(fn: Callable[[], Any], n: int, warmup: int = 10) -> np.ndarray:
    """Wall time of ``n`` single calls of ``fn`` (seconds each), after ``warmup`` calls.

    Each call is timed on its own (``perf_counter_ns``, about 0.1 us of overhead), so the p99
    includes garbage collection and scheduler noise as a control loop would see them.
    """
    for _ in range(warmup):
        fn()
    out = np.empty(n)
    clock = time.perf_counter_ns
    for k in range(n):
        t0 = clock()
        fn()
        out[k] = clock() - t0
    return out * 1e-9


def time_total(fn: Callable[[], Any], repeat: int = 1) -> np.ndarray:
    """Wall time (seconds) of each of ``repeat`` calls of a long-running ``fn`` (no warm-up)."""
    out = np.empty(repeat)
    for k in range(repeat):
        gc.collect()
        t0 = time.perf_counter()
        fn()
        out[k] = time.perf_counter() - t0
    return out


def stats(samples: Iterable[float], scale: float = 1.0) -> tuple[float, float]:
    """``(median, p99)`` of ``samples`` times ``scale``."""
    a = np.asarray(list(samples) if not isinstance(samples, np.ndarray) else samples, float)
    return float(np.median(a) * scale), float(np.percentile(a, 99) * scale)


def at_most(value: float | None, limit: float) -> bool | None:
    """``value <= limit`` (None when the value is missing)."""
    return None if value is None or not math.isfinite(value) else bool(value <= limit)


def at_least(value: float | None, limit: float) -> bool | None:
    """``value >= limit`` (None when the value is missing)."""
    return None if value is None or not math.isfinite(value) else bool(value >= limit)


def both(*flags: bool | None) -> bool | None:
    """All targets of a row met (None if any is unknown)."""
    if any(f is None for f in flags):
        return None
    return all(bool(f) for f in flags)


def machine() -> dict[str, Any]:
    """What the numbers were measured on; the load average says how busy the machine was."""
    info: dict[str, Any] = {
        "hostname": platform.node(),
        "platform": platform.platform(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "cpus": os.cpu_count(),
    }
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            for line in f:
                if line.startswith("model name"):
                    info["cpu"] = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    with contextlib.suppress(OSError):
        info["load_average_start"] = [round(x, 2) for x in os.getloadavg()]
    return info


def write_results(path: Path, rows: list[Row], groups: dict[str, list[str]], ctx: Context,
                  info: dict[str, Any], merge: bool,
                  groups_order: Iterable[str] = ()) -> dict[str, Any]:
    """Write ``results.json``; with ``merge`` the rows of groups not run now are kept (and named
    in ``previous_run_groups``). Rows are listed in ``groups_order``."""
    doc: dict[str, Any] = {"machine": info, "date": datetime.now(UTC).isoformat(timespec="seconds"),
                           "quick": ctx.quick, "rows": [], "groups": {}, "tables": {},
                           "notes": []}
    if merge and path.exists():
        try:
            old = json.loads(path.read_text(encoding="utf-8"))
        except (OSError, ValueError):
            old = {}
        keep = {g: names for g, names in old.get("groups", {}).items() if g not in groups}
        kept_names = {n for names in keep.values() for n in names}
        doc["rows"] = [r for r in old.get("rows", []) if r.get("name") in kept_names]
        doc["groups"].update(keep)
        doc["tables"].update({k: v for k, v in old.get("tables", {}).items()
                              if k.split(".", 1)[0] in keep})
        doc["notes"] = [n for n in old.get("notes", []) if n.split(":", 1)[0] in keep]
    doc["rows"] += [r.as_dict() for r in rows]
    doc["groups"].update(groups)
    doc["previous_run_groups"] = sorted(set(doc["groups"]) - set(groups))
    order = list(groups_order or doc["groups"])
    rank = {name: order.index(g) if g in order else len(order)
            for g, names in doc["groups"].items() for name in names}
    doc["rows"].sort(key=lambda r: rank.get(r["name"], len(order)))
    doc["tables"].update(ctx.tables)
    doc["notes"] += ctx.notes
    path.write_text(json.dumps(doc, indent=2) + "\n", encoding="utf-8")
    return doc


def _fmt(value: Any) -> str:
    if value is None:
        return "-"
    if isinstance(value, bool):
        return "yes" if value else "NO"
    if isinstance(value, float):
        if value == 0:
            return "0"
        if abs(value) >= 1e5 or abs(value) < 1e-2:
            return f"{value:.3g}"
        return f"{value:.4g}"
    return str(value)


def format_table(rows: list[dict[str, Any]]) -> str:
    """The rows as a fixed-width text table (the same one docs/performance.md keeps)."""
    head = ("row", "unit", "median", "p99", "baseline", "base med", "ratio", "target", "met")
    keys = ("name", "unit", "median", "p99", "baseline", "baseline_median", "ratio", "target",
            "met")
    cells = [head] + [tuple(_fmt(r.get(k)) for k in keys) for r in rows]
    widths = [max(len(c[i]) for c in cells) for i in range(len(head))]
    lines = []
    for n, c in enumerate(cells):
        lines.append("  ".join(s.ljust(w) for s, w in zip(c, widths, strict=True)).rstrip())
        if n == 0:
            lines.append("  ".join("-" * w for w in widths))
    return "\n".join(lines)


def format_markdown(rows: list[dict[str, Any]]) -> str:
    """The rows as a Markdown table."""
    head = ("row", "unit", "median", "p99", "baseline", "baseline median", "ratio", "target",
            "met")
    keys = ("name", "unit", "median", "p99", "baseline", "baseline_median", "ratio", "target",
            "met")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for r in rows:
        lines.append("| " + " | ".join(_fmt(r.get(k)).replace("|", "/") for k in keys) + " |")
    return "\n".join(lines)
