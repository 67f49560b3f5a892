"""``companion uav --config FILE``: the UAV companion daemon (roles ``alpha`` and ``beta``).

The node is :class:`companion.nodes.uav.UavNode` (``control: fuzzy``) or
:class:`companion.nodes.uav_guided.GuidedUavNode` (``control: guided``); starting the daemon is
the order to fly (see their docstrings). Safe exit on SIGTERM/SIGINT: land first. ``land_step``
runs at the loop rate (servo pulses keep flowing, the watchdog keeps being pinged) until the
node is ``landed()`` and its ``release()`` went out (on the ground, spooled down, disarmed), or
until ``--stop-budget`` seconds (default 150, inside the unit's ``TimeoutStopSec=180s``). While
landing the daemon asks systemd for more stop time (``EXTEND_TIMEOUT_USEC``) so that the budget,
not the unit's timeout, bounds the landing.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from companion.daemons.shell import DaemonSpec, Shell, run_daemon

#: seconds the landing may take before the daemon gives up and exits
DEFAULT_STOP_BUDGET_S = 150.0
#: how often (s) the stop timeout is extended while landing, and the margin it adds
EXTEND_EVERY_S = 5.0
EXTEND_MARGIN_S = 15.0


def make_node(cfg: Any, vehicle: Any, bus: Any, wall_clock: Any) -> Any:
    """The UAV node on the daemon's links: :class:`~companion.nodes.uav.UavNode` (``control:
    fuzzy``, the helicopter's own hover controllers) or :class:`~companion.nodes.uav_guided.
    GuidedUavNode` (``control: guided``, velocity setpoints for the autopilot), as the
    simulator's world picks them. Its vehicle link reads the autopilot's parameters at start-up
    and logs each one that does not match the config (:func:`companion.daemons.
    autopilot_params.uav_expectations`)."""
    from companion.daemons.autopilot_params import with_param_check

    if getattr(cfg, "control", "fuzzy") == "guided":
        from companion.nodes.uav_guided import GuidedUavNode

        return with_param_check(GuidedUavNode(cfg, vehicle, bus, wall_clock), cfg, wall_clock)
    from companion.nodes.uav import UavNode

    return with_param_check(UavNode(cfg, vehicle, bus, wall_clock), cfg, wall_clock)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--stop-budget", type=float, default=DEFAULT_STOP_BUDGET_S, metavar="S",
                        help="seconds the landing on SIGTERM may take "
                             f"(default {DEFAULT_STOP_BUDGET_S:g})")


def safe_exit(shell: Shell, node: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Land (or spool down), disarm, then give the RC channels back."""
    budget = max(0.0, float(args.stop_budget))
    phase = str(getattr(node.phase, "name", node.phase))
    shell.notifier.status(f"stopping: {shell.name} landing from {phase}")
    extend = getattr(shell.notifier, "extend_timeout", None)
    next_extend = [0.0]

    def keep_time(now: float, elapsed: float) -> None:
        if extend is not None and elapsed >= next_extend[0]:
            extend(max(0.0, budget - elapsed) + EXTEND_MARGIN_S)
            next_extend[0] = elapsed + EXTEND_EVERY_S

    def land(now: float) -> bool:
        node.land_step(now)
        return bool(node.landed()) and bool(node.release())

    seq = shell.sequence(land, budget, every=keep_time)
    landed = bool(node.landed())
    released = seq.completed or bool(node.release())
    if not released:
        shell.log.error("land_incomplete", landed=landed, phase=str(node.phase),
                        armed=bool(node.own.armed), budget_s=budget)
    return {"action": "land", "from_phase": phase, "landed": landed, "released": released,
            "safe": landed and released, "land_s": round(seq.elapsed_s, 3),
            "land_steps": seq.steps, "budget_exhausted": not seq.completed}


SPEC = DaemonSpec(prog="companion uav", kind="uav", make_node=make_node, safe_exit=safe_exit,
                  add_arguments=add_arguments)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``companion uav``."""
    return run_daemon(SPEC, argv)


if __name__ == "__main__":
    sys.exit(main())
