"""``sitl``: the simulated vehicle stack that stands in for the hardware."""

from __future__ import annotations

import sys

from companion.command import run

SUBCOMMANDS: dict[str, tuple[str, str]] = {
    "run": ("sitl.run", "run a scenario (lockstep by default, --realtime for real processes)"),
    "sweep": ("sitl.sweep", "run a campaign: seeds and variants of a scenario, judged together"),
    "vehicle": ("sitl.vehicle_main", "run one simulated vehicle in real time on a MAVLink link"),
    "radio": ("sitl.radio", "run the emulated field radio on UDP"),
    "kinematic": ("sitl.kinematic", "point-robot demonstration of the formation field"),
    "report": ("sitl.log_report", "formation metrics and figures from the vehicles' onboard logs"),
}


def main(argv: list[str] | None = None) -> int:
    return run("sitl", "Simulated helicopter, rovers, radio and world for the hybrid swarm.",
               SUBCOMMANDS, list(sys.argv[1:] if argv is None else argv))


if __name__ == "__main__":
    sys.exit(main())
