"""A long lockstep soak with faults: ``python -m tests.reliability.soak --hours 2``.

The field experiment's vehicles (UAV alpha, UGV betas 2-4) on its bursty radio, with a fault
cycle repeated every :data:`CYCLE_S` simulated seconds after a warm-up: the leader silent 5 s, a
30 m GPS jump for 1 s on one truck, a truck cut off the radio for 3 s, a truck's drive dead for
5 s (each cycle picks the next truck). Every simulated minute the soak checks that every true
state, every recorded command and every UGV core output is finite, and then drops what the world
recorded (the trace would otherwise grow by design). RSS (``/proc/self/status``) is taken after
the warm-up and at the end: the growth is what the companions, the simulator and the radio kept.

Prints one JSON object; exits 1 if a non-finite value was found or RSS grew by more than
``--max-growth-mb`` (20). tests/reliability/test_soak.py runs it for a few simulated minutes.
"""

from __future__ import annotations

import argparse
import gc
import json
import math
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np

from companion.config import load_config
from sitl.scenario import FaultConfig
from sitl.world import World

REPO = Path(__file__).resolve().parents[2]
BASE = REPO / "configs" / "scenarios" / "field-experiment.yaml"
UGVS = (2, 3, 4)
LEADER = 1
WARMUP_S = 60.0
CYCLE_S = 100.0
CHECK_EVERY_S = 60.0


def fault_cycle(duration_s: float) -> tuple[FaultConfig, ...]:
    """The faults of a soak of ``duration_s`` simulated seconds (module docstring)."""
    faults = []
    k = 0
    t = WARMUP_S
    while t < duration_s:
        truck = UGVS[k % len(UGVS)]
        faults += [
            FaultConfig(type="silence", sysid=LEADER, at_s=t + 5.0, duration_s=5.0),
            FaultConfig(type="gps_glitch", sysid=truck, at_s=t + 35.0, duration_s=1.0,
                        offset_m=(30.0, 0.0, 0.0)),
            FaultConfig(type="radio_loss", sysid=UGVS[(k + 1) % len(UGVS)], at_s=t + 60.0,
                        duration_s=3.0),
            FaultConfig(type="stop_dead", sysid=UGVS[(k + 2) % len(UGVS)], at_s=t + 85.0,
                        duration_s=5.0),
        ]
        k += 1
        t += CYCLE_S
    return tuple(faults)


def soak_scenario(duration_s: float) -> Any:
    base = load_config(BASE)
    return base.model_copy(update={"name": "soak", "duration_s": duration_s, "expect": (),
                                   "faults": fault_cycle(duration_s), "record_hz": 1.0})


def rss_kib() -> int:
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    raise RuntimeError("no VmRSS in /proc/self/status")


def _non_finite(world: World) -> list[str]:
    """Names of whatever recorded or computed value is not finite (empty: all is well)."""
    bad = []
    for sysid, unit in world.units.items():
        rec = unit.recorder
        for name, values in (("position", rec.position), ("velocity", rec.velocity),
                             ("heading", rec.heading)):
            if values and not np.all(np.isfinite(np.asarray(values, dtype=float))):
                bad.append(f"{sysid}.{name}")
        for name in ("steering_us", "throttle_us", "rotor_rpm"):
            values = rec.extra.get(name)
            if values and not np.all(np.isfinite(np.asarray(values, dtype=float))):
                bad.append(f"{sysid}.{name}")
        out = getattr(unit.node, "last_output", None)
        if out is None:
            continue
        if unit.kind == "rover":
            cmd = out.command
            vals = [*np.asarray(out.field_vector, dtype=float), cmd.speed_mps, cmd.steering_rad]
        else:
            vals = [float(v) for v in out.pulses.values()]
        if not all(math.isfinite(float(v)) for v in vals):
            bad.append(f"{sysid}.output")
    return bad


def _clear(world: World) -> None:
    for unit in world.units.values():
        rec = unit.recorder
        rec.times.clear()
        rec.position.clear()
        rec.velocity.clear()
        rec.heading.clear()
        rec.extra.clear()
    world.formation_log.clear()


def run(hours: float, max_growth_mb: float = 20.0, progress: bool = False) -> dict[str, Any]:
    duration = hours * 3600.0
    world = World(soak_scenario(duration))
    started = time.perf_counter()
    rss0: int | None = None
    non_finite: list[str] = []
    checks = 0
    steps = int(round(duration / world.dt))
    every = int(round(CHECK_EVERY_S / world.dt))
    for k in range(1, steps + 1):
        t = world.tick()
        if k % every and k != steps:
            continue
        checks += 1
        non_finite += [f"{t:.1f}:{name}" for name in _non_finite(world)]
        _clear(world)
        if rss0 is None and t >= min(WARMUP_S, duration / 2):
            gc.collect()
            rss0 = rss_kib()
        if progress:
            print(f"soak: {t / 60:.1f} min simulated, {time.perf_counter() - started:.0f} s wall",
                  file=sys.stderr, flush=True)
    gc.collect()
    rss1 = rss_kib()
    growth_mb = (rss1 - (rss0 or rss1)) / 1024.0
    applied = [entry for entry in world.faults.log if entry[3] == "start"]
    counters = {s: u.node.counters() for s, u in world.units.items()}
    result = {
        "simulated_s": duration,
        "wall_s": round(time.perf_counter() - started, 1),
        "checks": checks,
        "faults_applied": len(applied),
        "non_finite": non_finite[:20],
        "non_finite_count": len(non_finite),
        "rss_after_warmup_kib": rss0,
        "rss_end_kib": rss1,
        "rss_growth_mb": round(growth_mb, 2),
        "crashed": sorted(s for s, u in world.units.items() if u.sim.truth.crashed),
        "ugv_core": {s: {k: counters[s][k] for k in ("core_leader_lost", "core_gps_rejected",
                                                      "core_hold_steps", "core_steps")}
                     for s in UGVS},
    }
    result["ok"] = not non_finite and growth_mb <= max_growth_mb
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m tests.reliability.soak",
                                 description="Lockstep soak with faults (no NaN, flat memory).")
    ap.add_argument("--hours", type=float, default=2.0, help="simulated hours (default 2)")
    ap.add_argument("--max-growth-mb", type=float, default=20.0)
    ap.add_argument("--progress", action="store_true", help="report every simulated minute")
    args = ap.parse_args(argv)
    if not args.hours > 0:
        ap.error("--hours must be > 0")
    result = run(args.hours, args.max_growth_mb, args.progress)
    print(json.dumps(result, indent=2, sort_keys=True))
    return 0 if result["ok"] else 1


if __name__ == "__main__":
    sys.exit(main())
