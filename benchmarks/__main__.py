"""``python -m benchmarks [--quick] [--only NAME ...] [--out FILE] [--markdown]``.

Runs the groups in order, prints the table and writes the results file (default
``benchmarks/results.json``). With ``--only`` the rows of the other groups already in the file are
kept, so one group can be re-measured without re-running the rest.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import os
import sys
import time
import traceback
from pathlib import Path

from benchmarks.common import Context, Row, format_markdown, format_table, machine, write_results

GROUPS = ("field", "fuzzy", "companions", "latency", "simulator", "fieldbus")
DEFAULT_OUT = Path(__file__).resolve().parent / "results.json"


def run_group(name: str, ctx: Context) -> list[Row]:
    """The rows of one group; a group that fails gives one row saying so (and the traceback)."""
    module = importlib.import_module(f"benchmarks.{name}")
    try:
        return list(module.run(ctx))
    except Exception as exc:  # a broken group must not hide the others' numbers
        traceback.print_exc()
        ctx.notes.append(f"{name}: failed: {type(exc).__name__}: {exc}")
        return [Row(f"{name}: FAILED ({type(exc).__name__}: {exc})", "-", None, met=False)]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="python -m benchmarks", description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true",
                        help="fewer repetitions and shorter simulations (about a minute)")
    parser.add_argument("--only", action="append", choices=GROUPS, metavar="NAME",
                        help=f"run only this group (repeatable): {', '.join(GROUPS)}")
    parser.add_argument("--out", type=Path, default=DEFAULT_OUT, help="results file (JSON)")
    parser.add_argument("--markdown", action="store_true", help="print a Markdown table too")
    args = parser.parse_args(argv)
    ctx = Context(quick=args.quick)
    info = machine()
    selected = [g for g in GROUPS if not args.only or g in args.only]
    rows: list[Row] = []
    groups: dict[str, list[str]] = {}
    start = time.perf_counter()
    for name in selected:
        t0 = time.perf_counter()
        print(f"[{name}] ...", file=sys.stderr, flush=True)
        got = run_group(name, ctx)
        groups[name] = [r.name for r in got]
        rows += got
        print(f"[{name}] {time.perf_counter() - t0:.1f} s", file=sys.stderr, flush=True)
    info["wall_s"] = round(time.perf_counter() - start, 1)
    with contextlib.suppress(OSError):
        info["load_average_end"] = [round(x, 2) for x in os.getloadavg()]
    doc = write_results(args.out, rows, groups, ctx, info, merge=bool(args.only))
    print(format_table(doc["rows"]))
    for key, table in doc["tables"].items():
        print(f"\n{key}:")
        for line in table:
            print("  " + "  ".join(f"{k}={v}" for k, v in line.items()))
    for note in doc["notes"]:
        print(f"note: {note}")
    if args.markdown:
        print()
        print(format_markdown(doc["rows"]))
    print(f"\nwrote {args.out} ({info['wall_s']} s)", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
