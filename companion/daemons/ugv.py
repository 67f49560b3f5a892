"""``companion ugv --config FILE``: the UGV companion daemon (roles ``beta`` and ``convoy``).

The node is :class:`companion.nodes.ugv.UgvNode`. Safe exit on SIGTERM/SIGINT: brake to a stop
(``stop_step`` at the loop rate until ``stopped()`` or ``--stop-budget`` seconds, default 3),
then ``release()`` (HOLD, every RC override given back), so the truck is left standing and the
RC transmitter has control again. systemd's ``TimeoutStopSec=30s`` is well above the budget.
"""

from __future__ import annotations

import argparse
import os
import sys
from typing import Any

from companion.daemons.shell import DaemonSpec, Shell, run_daemon

#: seconds the exit sequence may brake before it releases anyway
DEFAULT_STOP_BUDGET_S = 3.0


def make_node(cfg: Any, vehicle: Any, bus: Any, wall_clock: Any) -> Any:
    """The UGV node on the daemon's links; under systemd (``$STATE_DIRECTORY``) its remembered
    neighbours persist there (:mod:`companion.nodes.peer_memory`). Its vehicle link reads the
    autopilot's parameters at start-up and logs each one that does not match the config
    (:mod:`companion.daemons.autopilot_params`)."""
    from companion.daemons.autopilot_params import with_param_check
    from companion.nodes.peer_memory import PeerMemoryFile, default_path
    from companion.nodes.ugv import UgvNode

    path = default_path(int(cfg.vehicle.sysid), os.environ)
    o = cfg.field.origin
    memory = None if path is None else PeerMemoryFile(path, (o.lat, o.lon, o.alt))
    return with_param_check(UgvNode(cfg, vehicle, bus, wall_clock, memory), cfg, wall_clock)


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--stop-budget", type=float, default=DEFAULT_STOP_BUDGET_S, metavar="S",
                        help="seconds to brake to a stop on SIGTERM before releasing "
                             f"(default {DEFAULT_STOP_BUDGET_S:g})")


def safe_exit(shell: Shell, node: Any, args: argparse.Namespace) -> dict[str, Any]:
    """Brake until stopped (or the budget), then HOLD and release the overrides."""
    shell.notifier.status(f"stopping: {shell.name} braking")

    def brake(now: float) -> bool:
        node.stop_step(now)
        return bool(node.stopped())

    seq = shell.sequence(brake, max(0.0, float(args.stop_budget)))
    node.release()
    stopped = bool(node.stopped())
    return {"action": "stop", "stopped": stopped, "safe": stopped, "released": True,
            "stop_s": round(seq.elapsed_s, 3), "stop_steps": seq.steps,
            "budget_exhausted": not seq.completed}


SPEC = DaemonSpec(prog="companion ugv", kind="ugv", make_node=make_node, safe_exit=safe_exit,
                  add_arguments=add_arguments)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``companion ugv``."""
    return run_daemon(SPEC, argv)


if __name__ == "__main__":
    sys.exit(main())
