"""``companion``: the command run on a vehicle's onboard computer."""

from __future__ import annotations

import sys

from companion.command import run

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "uav": ("companion.daemons.uav", "run the UAV companion daemon (--config FILE)"),
    "ugv": ("companion.daemons.ugv", "run the UGV companion daemon (--config FILE)"),
    "check": ("companion.config.check", "validate config files (exit 0 valid, 2 invalid)"),
    "config": ("companion.config.install",
               "install configs with the files they reference (config install SRC... DEST)"),
    "status": ("companion.status", "print a vehicle's health, position, armed state and mode"),
    "fuzzy": ("companion.fuzzy.builder", "build fuzzy rule bases (fuzzy build ...)"),
    "dialect": ("companion.link.dialect.install",
                "let mavlogdump/MAVProxy decode FORMATION (dialect install)"),
}


def main(argv: list[str] | None = None) -> int:
    return run("companion", "Hybrid swarm companion: formation control over MAVLink.",
               SUBCOMMANDS, list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
