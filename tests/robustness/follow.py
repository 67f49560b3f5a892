"""Lockstep runs of a UAV alpha and UGV betas, judged on truth (issue 14's follower mechanisms).

:func:`fly` runs a scenario of ``tests/robustness`` in a :class:`sitl.world.World` and records,
at every recording tick: each vehicle's true position and speed, the heading and ring the alpha
last broadcast (its ``FieldBus.broadcast_formation`` calls, wrapped), and each beta's decision
(state, the heading it steered by, its estimate's validity, its drive command). The judgement
(:meth:`Flight.in_band`, :meth:`Flight.closest_pair`, ...) uses the true positions only: a
follower is in the band when its true position is inside ``[R* - dR_in, R* + dR_out]`` (eq 6)
around the alpha's true position with the heading and ring the alpha broadcast, and its own
position estimate is valid.

``gap`` silences the alpha's FORMATION (not its position) over ``(start, end)`` seconds: what a
radio burst that spares the positions does, deterministically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from sitl.world import World, load_scenario

HERE = Path(__file__).resolve().parent
#: every mechanism beyond the paper off (docs/equations.md, "Beyond the paper")
PAPER = {"formation.beyond_paper": "paper", "drive.max_lateral_accel_mps2": None,
         "drive.behind_min_mps": 0.0}


def beta_patch(values: dict[str, Any]) -> dict[str, Any]:
    """A scenario patch setting ``values`` (dotted paths) for every role-beta vehicle."""
    return {"overrides": [{"set": dict(values), "role": "beta"}]}


@dataclass
class Flight:
    """What :func:`fly` recorded; arrays are (T,) or (T, 2) over the recording ticks, the
    per-beta ones keyed by system id."""

    times: np.ndarray
    alpha_xy: np.ndarray
    phi: np.ndarray  # the alpha's last broadcast heading (rad; NaN before the first)
    r_star: np.ndarray
    gamma: np.ndarray
    armed: np.ndarray  # the alpha's autopilot armed
    dr_in: float
    dr_out: float
    dr_avoid: float
    wheelbase_m: float
    xy: dict[int, np.ndarray] = field(default_factory=dict)
    speed: dict[int, np.ndarray] = field(default_factory=dict)
    valid: dict[int, np.ndarray] = field(default_factory=dict)
    state: dict[int, np.ndarray] = field(default_factory=dict)
    heading_used: dict[int, np.ndarray] = field(default_factory=dict)
    steer: dict[int, np.ndarray] = field(default_factory=dict)
    #: at the end, each beta's peer table: peer sysid -> the h_acc it relayed (m, NaN: none)
    peer_accuracy: dict[int, dict[int, float]] = field(default_factory=dict)

    @property
    def betas(self) -> list[int]:
        return sorted(self.xy)

    def radius(self, sysid: int) -> np.ndarray:
        """The true weighted radius (eq 5) of ``sysid`` around the alpha, in the broadcast frame
        (eq 3)."""
        d = self.xy[sysid] - self.alpha_xy
        c, s = np.cos(self.phi), np.sin(self.phi)
        xr = c * d[:, 0] + s * d[:, 1]
        yr = -s * d[:, 0] + c * d[:, 1]
        return np.hypot(xr, self.gamma * yr)

    def in_band(self, sysid: int) -> np.ndarray:
        r = self.radius(sysid)
        ok = (r >= self.r_star - self.dr_in) & (r <= self.r_star + self.dr_out)
        return ok & self.valid[sysid] & np.isfinite(self.phi)

    def occupancy(self, mask: np.ndarray) -> float:
        """Fraction of the beta samples within ``mask`` (T,) that are in the band."""
        inside = np.array([self.in_band(s)[mask] for s in self.betas])
        return float(inside.mean())

    def excursions(self, mask: np.ndarray) -> list[tuple[int, float, float]]:
        """``(sysid, start, duration)`` of every run of samples out of the band within
        ``mask``; the duration runs to the next sample in the band (or the mask's end)."""
        out = []
        t = self.times
        for sid in self.betas:
            bad = ~self.in_band(sid) & mask
            start = None
            for k in range(len(t)):
                if bad[k] and start is None:
                    start = k
                elif not bad[k] and start is not None:
                    out.append((sid, float(t[start]), float(t[k] - t[start])))
                    start = None
            if start is not None:
                out.append((sid, float(t[start]), float(t[-1] - t[start])))
        return out

    def closest_pair(self, mask: np.ndarray) -> float:
        """The smallest true distance between two betas within ``mask`` (m)."""
        best = math.inf
        ids = self.betas
        for i, a in enumerate(ids):
            for b in ids[i + 1:]:
                d = np.hypot(*(self.xy[a] - self.xy[b])[mask].T)
                if d.size:
                    best = min(best, float(d.min()))
        return best

    def lateral_accel(self, sysid: int) -> np.ndarray:
        """``v^2 tan|delta| / L`` (m/s^2): the lateral acceleration the commanded front-wheel
        angle asks for at the truck's true speed."""
        return self.speed[sysid] ** 2 * np.tan(np.abs(self.steer[sysid])) / self.wheelbase_m

    def heading_error(self, sysid: int) -> np.ndarray:
        """|heading the beta steered by - the alpha's last broadcast heading| (rad; NaN while
        holding)."""
        return np.abs(np.remainder(self.heading_used[sysid] - self.phi + math.pi, math.tau)
                      - math.pi)


def fly(name: str, patch: dict[str, Any] | None = None, duration: float | None = None,
        seed: int | None = None, gap: tuple[float, float] | None = None) -> Flight:
    """Run ``tests/robustness/<name>.yaml`` (with ``patch``, see ``sitl.world.load_scenario``)
    for ``duration`` s (default the scenario's) and record it (module docstring)."""
    scenario = load_scenario(HERE / f"{name}.yaml", patch)
    world = World(scenario, seed=seed)
    alpha = next(u for u in world.units.values() if u.role == "alpha")
    betas = [u for u in world.units.values() if u.role == "beta"]
    sent: dict[str, Any] = {"phi": math.nan, "r_star": math.nan, "gamma": math.nan}
    bus = alpha.node.links.bus
    broadcast = bus.broadcast_formation

    def recording_broadcast(now, center, heading, params, *args, **kwargs):
        if gap is not None and gap[0] <= now < gap[1]:
            return None
        sent.update(phi=float(heading), r_star=float(params.r_star), gamma=float(params.gamma))
        return broadcast(now, center, heading, params, *args, **kwargs)

    bus.broadcast_formation = recording_broadcast
    params = betas[0].cfg.formation.to_params()
    rec: dict[str, list] = {k: [] for k in ("t", "a", "phi", "r_star", "gamma", "armed")}
    per = {u.sysid: {k: [] for k in ("xy", "v", "ok", "st", "hd", "steer")} for u in betas}
    every = max(1, int(round(world.record_period / world.dt)))
    steps = int(round(float(duration or scenario.duration_s) / world.dt))
    for k in range(steps):
        t = world.tick()
        if k % every:
            continue
        rec["t"].append(t)
        rec["a"].append(alpha.sim.truth.position[:2].copy())
        rec["armed"].append(bool(alpha.sim.armed))
        for key in ("phi", "r_star", "gamma"):
            rec[key].append(sent[key])
        for u in betas:
            p = per[u.sysid]
            truth = u.sim.truth
            p["xy"].append(truth.position[:2].copy())
            p["v"].append(float(np.hypot(*truth.velocity[:2])))
            p["ok"].append(bool(u.node.own.valid))
            out = u.node.last_output
            used = None if out is None else out.formation
            p["st"].append("" if out is None else out.state.value)
            p["hd"].append(math.nan if used is None else float(used.heading))
            p["steer"].append(0.0 if out is None else float(out.command.steering_rad))
    flight = Flight(
        times=np.array(rec["t"]), alpha_xy=np.array(rec["a"]), phi=np.array(rec["phi"]),
        r_star=np.array(rec["r_star"]), gamma=np.array(rec["gamma"]),
        armed=np.array(rec["armed"]), dr_in=params.dr_in, dr_out=params.dr_out,
        dr_avoid=params.dr_avoid, wheelbase_m=float(betas[0].cfg.drive.wheelbase_m),
    )
    for sid, p in per.items():
        flight.xy[sid] = np.array(p["xy"])
        flight.speed[sid] = np.array(p["v"])
        flight.valid[sid] = np.array(p["ok"])
        flight.state[sid] = np.array(p["st"])
        flight.heading_used[sid] = np.array(p["hd"])
        flight.steer[sid] = np.array(p["steer"])
    for u in betas:
        table = u.node.links.bus.peers
        flight.peer_accuracy[u.sysid] = {q.sysid: q.h_acc for q in table.all()}
    return flight
