"""Field rows: one vehicle's field vector, batches with avoidance, growth with the swarm size.

Workload: robots scattered uniformly at one per 36 m^2 (about nine neighbours within the
avoidance cutoff ``2 dR_avoid`` = 10 m of Table 1), around a formation centre at the origin with
``phi`` = 0.3 rad. The library (:func:`companion.formation.field_vector`) is compared with

* a straightforward all-pairs numpy version: the same formation field plus every pair's eq 14/15
  term from a dense distance matrix (in row blocks, so 10,000 robots fit in memory);
* a per-robot Python loop: the library's one-vehicle call per robot, with all robots as its
  neighbours (for large swarms timed on a sample of robots and scaled up; the row says so).

All three give the same vectors (checked in the run to 1e-9).
"""

from __future__ import annotations

import math

import numpy as np

from benchmarks.common import Context, Row, at_least, at_most, both, stats, time_calls, time_total
from companion.formation import FormationParams, field_vector, formation_vector

PARAMS = FormationParams.table1()
CENTER = np.zeros(2)
HEADING = 0.3
SPACING_M2 = 36.0


def swarm(n: int, seed: int = 0) -> np.ndarray:
    """``n`` robots uniform in a square at one robot per :data:`SPACING_M2`."""
    side = math.sqrt(n * SPACING_M2)
    return np.random.default_rng(seed).uniform(-side / 2, side / 2, (n, 2))


def allpairs_field(points: np.ndarray, neighbors: np.ndarray, block: int = 1000) -> np.ndarray:
    """The straightforward version: formation field + dense all-pairs avoidance (eqs 13-16).

    Every pair's weight ``kappa / (1 + exp(alpha_avoid (d - dR_avoid)))`` (eq 14) from a dense
    distance matrix, zero from the cutoff ``2 dR_avoid`` on, like the library.
    """
    out = formation_vector(points, CENTER, HEADING, PARAMS)
    cutoff = 2.0 * PARAMS.dr_avoid
    alpha = PARAMS.alpha_avoid
    with np.errstate(over="ignore"):
        for lo in range(0, points.shape[0], block):
            dx = points[lo:lo + block, 0, None] - neighbors[None, :, 0]
            dy = points[lo:lo + block, 1, None] - neighbors[None, :, 1]
            d = np.sqrt(dx * dx + dy * dy)
            w = PARAMS.kappa / (1.0 + np.exp(alpha * (d - PARAMS.dr_avoid)))
            w[d >= cutoff] = 0.0
            out[lo:lo + block, 0] += (w * dx).sum(axis=1)
            out[lo:lo + block, 1] += (w * dy).sum(axis=1)
    return out


def loop_field(points: np.ndarray, neighbors: np.ndarray, rows: int | None = None) -> np.ndarray:
    """The per-robot loop: one library call per robot (the first ``rows`` robots only)."""
    n = points.shape[0] if rows is None else rows
    return np.array([field_vector(points[i], CENTER, HEADING, PARAMS, neighbors)
                     for i in range(n)])


def _check(name: str, got: np.ndarray, ref: np.ndarray, ctx: Context) -> bool:
    err = float(np.max(np.abs(got - ref))) if got.size else 0.0
    ok = err <= 1e-9 * (1.0 + float(np.max(np.abs(ref))))
    ctx.notes.append(f"field: {name}: library vs baseline max |difference| {err:.2e}"
                     f"{'' if ok else ' (MISMATCH)'}")
    return ok


def one_vehicle(ctx: Context) -> list[Row]:
    p = np.array([6.0, 2.0])
    nb = np.array([[3.0, 1.0], [5.0, -2.0], [8.0, 8.0]])
    ref = allpairs_field(p[None, :], nb)[0]
    ok = _check("one vehicle", field_vector(p, CENTER, HEADING, PARAMS, nb), ref, ctx)
    n = ctx.pick(20000, 3000)
    med, p99 = stats(time_calls(lambda: field_vector(p, CENTER, HEADING, PARAMS, nb), n), 1e6)
    base = stats(time_calls(lambda: allpairs_field(p[None, :], nb), n // 4), 1e6)[0]
    return [Row("field: one vehicle, 3 neighbours", "us", med, p99, "all-pairs numpy", base,
                "median <= 50 us", both(at_most(med, 50.0), ok))]


def batches(ctx: Context) -> list[Row]:
    rows = []
    for n in (40, 1000, 10000):
        pts = swarm(n)
        lib = field_vector(pts, CENTER, HEADING, PARAMS, pts)
        ok = _check(f"{n} robots", lib, allpairs_field(pts, pts), ctx)
        reps = {40: ctx.pick(2000, 300), 1000: ctx.pick(200, 30), 10000: ctx.pick(30, 5)}[n]
        med, p99 = stats(time_calls(lambda p=pts: field_vector(p, CENTER, HEADING, PARAMS, p),
                                    reps, warmup=2), 1e3)
        base_reps = {40: ctx.pick(500, 100), 1000: ctx.pick(20, 5), 10000: 1}[n]
        # All-pairs work is exactly linear in the rows evaluated: at 10,000 robots a quarter of
        # the rows (of all 10,000 columns) is timed and scaled, which keeps the suite short.
        base_rows = n if n < 10000 else ctx.pick(2500, 1000)
        base = float(np.median(time_total(
            lambda p=pts, r=base_rows: allpairs_field(p[:r], p), base_reps))) * 1e3 * n / base_rows
        sample = min(n, ctx.pick(200, 50))
        lp = loop_field(pts, pts, sample)
        ok = _check(f"{n} robots, per-robot loop (first {sample})", lib[:sample], lp, ctx) and ok
        loop_s = float(np.median(time_total(lambda p=pts, s=sample: loop_field(p, p, s),
                                            ctx.pick(3, 1))))
        loop_ms = loop_s * (n / sample) * 1e3
        label = "per-robot Python loop" + ("" if sample == n else
                                           f" (timed on {sample} robots, scaled to {n})")
        if n == 10000:
            target = "median <= 50 ms and >= 20x all-pairs"
            met = both(at_most(med, 50.0), at_least(base / med, 20.0), ok)
        else:
            target, met = None, (None if ok else False)
        base_label = "all-pairs numpy" + (" (one run)" if base_reps == 1 else "") + (
            "" if base_rows == n else f" (timed on {base_rows:,} of {n:,} rows, scaled)")
        rows.append(Row(f"field: {n:,} robots with avoidance", "ms", med, p99,
                        base_label, base, target, met))
        rows.append(Row(f"field: {n:,} robots with avoidance vs loop", "ms", med, p99, label,
                        loop_ms, None, None if ok else False))
    return rows


def growth(ctx: Context) -> list[Row]:
    sizes = (10, 100, 1000, 10000, 100000)
    table = []
    cost = {}
    for n in sizes:
        pts = swarm(n, seed=1)
        reps = max(3, min(ctx.pick(200, 30), int(2e5 // n)))
        med = float(np.median(time_calls(
            lambda p=pts: field_vector(p, CENTER, HEADING, PARAMS, p), reps, warmup=1)))
        cost[n] = med
        table.append({"robots": n, "median_ms": round(med * 1e3, 4),
                      "us_per_robot": round(med / n * 1e6, 3)})
    ctx.tables["field.growth"] = table
    slope = math.log(cost[100000] / cost[1000]) / math.log(100.0)
    return [Row("field: growth exponent 1,000 -> 100,000 robots", "log-log slope", slope,
                None, None, None, "<= 1.2 (close to linear)", at_most(slope, 1.2))]


def run(ctx: Context) -> list[Row]:
    """Every field row (see the module docstring)."""
    return one_vehicle(ctx) + batches(ctx) + growth(ctx)
