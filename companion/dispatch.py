"""Subcommand dispatch shared by the ``companion`` and ``sitl`` commands.

Each subcommand lives in its own module exposing ``main(argv) -> int`` and is imported only when
chosen, so ``--help`` is fast and a command runs on a machine missing another one's hardware.
"""

from __future__ import annotations

import argparse
import importlib


def dispatch(prog: str, description: str, subcommands: dict[str, tuple[str, str]],
             argv: list[str]) -> int:
    """Run ``subcommands[argv[0]]`` (module path, help text) with the remaining arguments."""
    parser = argparse.ArgumentParser(
        prog=prog,
        description=description,
        epilog="\n".join(f"  {name:10s} {text}" for name, (_, text) in subcommands.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("command", choices=sorted(subcommands), help="what to run")
    if not argv or argv[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if argv else 2
    args = parser.parse_args(argv[:1])
    module = importlib.import_module(subcommands[args.command][0])
    return int(module.main(argv[1:]) or 0)
