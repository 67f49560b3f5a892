"""``companion``: the command run on a vehicle's onboard computer.

Each subcommand lives in its own module and is imported only when chosen, so that
``companion check`` works on a machine without a serial port and ``companion --help`` is fast.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "uav": ("companion.uav.daemon", "run the UAV companion daemon (--config FILE)"),
    "ugv": ("companion.ugv.daemon", "run the UGV companion daemon (--config FILE)"),
    "check": ("companion.config.check", "validate config files (exit 0 valid, 2 invalid)"),
    "status": ("companion.status", "print a vehicle's health, position, armed state and mode"),
    "fuzzy": ("companion.fuzzy.builder", "build fuzzy rule bases (fuzzy build ...)"),
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="companion",
        description="Hybrid swarm companion: formation control over MAVLink.",
        epilog="\n".join(f"  {name:8s} {text}" for name, (_, text) in SUBCOMMANDS.items()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("command", choices=sorted(SUBCOMMANDS), help="what to run")
    if not argv or argv[0] in ("-h", "--help"):
        parser.print_help()
        return 0 if argv else 2
    args = parser.parse_args(argv[:1])
    module = importlib.import_module(SUBCOMMANDS[args.command][0])
    return int(module.main(argv[1:]) or 0)


if __name__ == "__main__":
    sys.exit(main())
