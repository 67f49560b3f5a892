"""``sitl``: the simulated vehicle stack that stands in for the hardware.

Each subcommand lives in its own module and is imported only when chosen.
"""

from __future__ import annotations

import argparse
import importlib
import sys

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("sitl.run", "run a scenario (lockstep by default, --realtime for real processes)"),
    "vehicle": ("sitl.vehicle_main", "run one simulated vehicle in real time on a MAVLink link"),
    "radio": ("sitl.radio", "run the emulated field radio on UDP"),
    "kinematic": ("sitl.kinematic", "point-robot demonstration of the formation field"),
}


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = argparse.ArgumentParser(
        prog="sitl",
        description="Simulated helicopter, rovers, radio and world for the hybrid swarm.",
        epilog="\n".join(f"  {name:10s} {text}" for name, (_, text) in SUBCOMMANDS.items()),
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
