"""Companion rows: one UAV core step and one UGV core step (p50, p99).

* UAV: :class:`companion.uav.core.UavCore` built from configs/fleet/uav-1.yaml by the UAV node's
  own mapping (:func:`companion.nodes.uav.core_from_config`), flown through its plan at the 50 Hz
  loop rate on a synthetic state that follows the core's hover target with noise. Only the
  airborne steps are timed (TAKEOFF, MISSION, LAND: the four fuzzy controllers, the state machine,
  CCPM mixing and eq 17 all run); ground steps skip the controllers.
* UGV: :class:`companion.ugv.core.UgvCore` from configs/fleet/ugv-2.yaml (a beta: leader, two
  peers to avoid, field vector, drive) and configs/fleet/convoy-101.yaml (the convoy lead: road
  projection, pure pursuit and the enclosing ellipse of itself and its two members), built as the
  UGV node builds it (:meth:`UgvCoreParams.from_config`), at the 20 Hz loop rate.
"""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np

from benchmarks.common import Context, Row, at_most, stats
from companion.config import load_config
from companion.state import PeerState, VehicleState

FLEET = Path(__file__).resolve().parent.parent / "configs" / "fleet"


def _timed(fn, *args):
    """``fn(*args)`` with its wall time and its thread CPU time (seconds)."""
    c0 = time.thread_time_ns()
    t0 = time.perf_counter_ns()
    out = fn(*args)
    t1 = time.perf_counter_ns()
    c1 = time.thread_time_ns()
    return out, ((t1 - t0) * 1e-9, (c1 - c0) * 1e-9)


def uav_steps(n_airborne: int, seed: int = 0) -> np.ndarray:
    """``(n, 2)`` seconds (wall, CPU) per airborne :meth:`UavCore.step` on the uav-1 plan."""
    from companion.nodes.uav import core_from_config
    from companion.uav.flight import FlightPhase, Waypoint

    cfg = load_config(FLEET / "uav-1.yaml")
    core = core_from_config(cfg)
    rng = np.random.default_rng(seed)
    dt = 1.0 / float(cfg.loop_rate_hz)
    plan = [Waypoint(float(w[0]), float(w[1]), float(w[2])) for w in cfg.flight_plan.waypoints]
    core.arm(0.0)
    core.start(0.0, plan)
    pos = np.zeros(3)
    vel = np.zeros(3)
    heading = 0.0
    airborne = (FlightPhase.TAKEOFF, FlightPhase.MISSION, FlightPhase.LAND)
    times: list[float] = []
    now = 0.0
    steps = 0
    while len(times) < n_airborne and steps < 200_000:
        steps += 1
        state = VehicleState(
            time=now, position=pos + rng.normal(0.0, 0.05, 3),
            velocity=vel + rng.normal(0.0, 0.05, 3),
            acceleration=rng.normal(0.0, 0.2, 3), heading=heading + rng.normal(0.0, 0.01),
            roll=rng.normal(0.0, 0.02), pitch=rng.normal(0.0, 0.02),
            angular_rate=rng.normal(0.0, 0.05, 3), armed=True, mode="STABILIZE", valid=True)
        out, dt_s = _timed(core.step, now, state)
        if out.phase in airborne:
            times.append(dt_s)
        if out.target is not None and out.phase not in (FlightPhase.SPOOL_UP,):
            goal = out.target.position
            new = pos + np.clip(goal - pos, -2.0 * dt, 2.0 * dt)
            vel = (new - pos) / dt
            pos = new
            heading = out.target.heading
        if out.phase == FlightPhase.DISARMED and len(times) > 0:
            core.arm(now)
            core.start(now, plan)
        now += dt
    return np.array(times).reshape(-1, 2)


def _own(x: float, y: float, heading: float, t: float, v=(0.0, 0.0)) -> VehicleState:
    return VehicleState(time=t, position=np.array([x, y, 0.0]), velocity=np.array([*v, 0.0]),
                        heading=heading, valid=True, armed=True, mode="MANUAL")


def _peer(sysid: int, x: float, y: float, t: float, v=(0.0, 0.0)) -> PeerState:
    return PeerState(sysid=sysid, position=np.array([x, y, 0.0]), velocity=np.array([*v, 0.0]),
                     heading=0.0, sent_time=t, received_at=t)


def ugv_steps(config: str, n: int, seed: int = 0) -> np.ndarray:
    """``(n, 2)`` seconds (wall, CPU) per :meth:`UgvCore.step` for a truck config."""
    from companion.nodes.common import geo_frame
    from companion.ugv.core import UgvCore, UgvCoreParams

    cfg = load_config(FLEET / config)
    geo = geo_frame(cfg)
    core = UgvCore(UgvCoreParams.from_config(
        cfg, to_enu=lambda lat, lon: geo.to_enu(lat, lon, geo.alt0)))
    rng = np.random.default_rng(seed)
    dt = 1.0 / float(cfg.loop_rate_hz)
    convoy = cfg.role == "convoy"
    times = np.empty((n, 2))
    for k in range(n + 50):
        t = k * dt
        jitter = rng.normal(0.0, 0.3, 6)
        if convoy:
            x = 1.0 * t % 190.0
            own = _own(x + jitter[0], jitter[1], 0.0, t, (1.0, 0.0))
            peers = {102: _peer(102, x - 6 + jitter[2], jitter[3], t, (1.0, 0.0)),
                     103: _peer(103, x - 12 + jitter[4], jitter[5], t, (1.0, 0.0))}
        else:
            lx = 0.5 * t % 100.0
            own = _own(lx + 5 + jitter[0], 4 + jitter[1], 0.3, t, (0.5, 0.0))
            peers = {1: _peer(1, lx, 0.0, t, (0.5, 0.0)),
                     3: _peer(3, lx - 4 + jitter[2], -6 + jitter[3], t),
                     4: _peer(4, lx + 2 + jitter[4], 7 + jitter[5], t)}
        _, s = _timed(core.step, t, own, peers)
        if k >= 50:
            times[k - 50] = s
    return times


def _rows(name: str, samples: np.ndarray, limit: float, ctx: Context) -> list[Row]:
    wall = stats(samples[:, 0], 1e6)
    cpu = stats(samples[:, 1], 1e6)
    target = f"p99 <= {limit:g} us"
    return [Row(f"companions: {name}", "us", *wall, None, None, target + " (wall clock)",
                at_most(wall[1], limit)),
            Row(f"companions: {name}, CPU time", "us", *cpu, None, None, target + " (thread CPU)",
                at_most(cpu[1], limit))]


def run(ctx: Context) -> list[Row]:
    """The companion rows (see the module docstring).

    Each step is timed twice: wall clock (what a loop sees, including preemption by whatever else
    the machine runs) and thread CPU time (the step's own cost, including garbage collection).
    """
    n = ctx.pick(6000, 1500)
    ctx.notes.append("companions: wall-clock p99 includes preemption by other processes; the "
                     "CPU-time rows measure the step itself (see machine.load_average_*)")
    return (_rows("UAV core step (airborne, uav-1)", uav_steps(n), 250.0, ctx)
            + _rows("UGV core step (beta ugv-2, 2 peers)", ugv_steps("ugv-2.yaml", n), 200.0, ctx)
            + _rows("UGV core step (convoy lead, ellipse)", ugv_steps("convoy-101.yaml", n), 200.0,
                    ctx))
