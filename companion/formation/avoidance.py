"""Avoidance of other swarm members and obstacles (docs/equations.md, eqs 13-16).

    v_avoid(p) = sum_j S_avoid(|p - p_j|) (p - p_j)          (eq 15 summed, eq 14 corrected)

Only neighbours closer than the cutoff ``2 dR_avoid`` are summed: a farther one contributes less
than ``2 eps dR_avoid`` (for ``ln((kappa - eps)/eps) > 2``, true of any practical tuning). The
cutoff is applied on every code path, so the result never depends on which path ran:

* one point with a few neighbours: plain floats (:func:`avoid_one`);
* small problems (``N * M <= 4096``): a dense all-pairs evaluation;
* larger ones: the cell list of :mod:`companion.formation.cells` in plain numpy, in blocks of
  :data:`QUERY_BLOCK` points and at most :data:`PAIR_BLOCK` candidate pairs, in arrays the
  thread keeps between calls. A swarm avoiding itself visits each pair once and adds its eq 15
  term to one robot and subtracts it from the other. Cost ``O(N log N + pairs)``, i.e.
  ``O(N k)`` for ``k`` neighbours.

The array paths agree to rounding: both keep exactly the pairs with ``hypot(dx, dy) <
2 dR_avoid``; they sum the terms in different orders, and the cell list's eq 14 is written
``kappa / (1 + exp(alpha (d - dR)))``, equal to the saturated logistic to a few units in the
last place (tests/formation: within 1e-12 of a dense reference).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.formation import cells
from companion.formation.limiting import _EXP_CAP, _scaled, logistic
from companion.formation.params import FormationParams, avoid_slope

DENSE_MAX_PAIRS = 4096
#: one point with at most this many others takes the plain-math path (:func:`avoid_one`)
SMALL_NEIGHBORS = 64
#: candidate pairs per block of the cell-list path (its arrays then stay in cache)
PAIR_BLOCK = 65536
#: queries per block of the cell-list path (halved where their candidates overflow)
QUERY_BLOCK = 4096


def _weights(d: NDArray[np.float64], kappa: float, alpha: float, dr: float, cutoff: float):
    return np.where(d < cutoff, kappa * logistic(_scaled(alpha, dr - d)), 0.0)


def avoid_one(
    x: float,
    y: float,
    others: list,
    kappa: float,
    alpha: float,
    dr: float,
    margins: Sequence[float] | None = None,
    logit: float | None = None,
) -> tuple[float, float]:
    """Eq 15 summed at one point ``(x, y)`` over ``others`` (a list of ``[x, y]``), plain math.

    The single-vehicle fast path of :func:`avoidance_vector`: the same weights and cutoff as the
    array paths, without numpy's per-call overhead (a truck has a handful of neighbours).

    Beyond the paper: ``margins`` (one length in metres per neighbour, or None) widens
    ``dR_avoid`` to ``dr + margins[j]`` for neighbour ``j``, with the slope of eq 16 for that
    width (``logit / (dr + margins[j])``, ``logit = ln((kappa - eps)/eps)``) and the cutoff
    ``2 (dr + margins[j])``: eq 14's curve stretched, so the pair keeps its spacing in truth
    when each position is uncertain by about the margin. Margins of 0 give eq 14 exactly.
    """
    vx, vy, _ = avoid_against(x, y, others, kappa, alpha, dr, margins, logit)
    return vx, vy


def avoid_against(
    x: float,
    y: float,
    others: list,
    kappa: float,
    alpha: float,
    dr: float,
    margins: Sequence[float] | None = None,
    logit: float | None = None,
    toward: tuple[float, float] = (0.0, 0.0),
) -> tuple[float, float, float]:
    """:func:`avoid_one`'s ``(vx, vy)`` and, for a direction ``toward`` (a unit vector), how hard
    the neighbours push against it: ``sum_j max(0, -(v_j . toward))`` over the eq 15 terms
    ``v_j`` (0 for ``toward = (0, 0)``). A neighbour ahead counts; one behind, pushing the point
    on, does not, so the push of a queue's tail is not passed on to its head
    (:func:`companion.formation.field.field_at`'s ``tangential_yield``)."""
    if margins is None:
        margins = itertools.repeat(0.0)
    elif len(margins) != len(others):
        raise ValueError(f"{len(margins)} margins for {len(others)} neighbours")
    elif logit is None:
        raise ValueError("margins need the logit ln((kappa - eps)/eps) of eq 16")
    tx, ty = toward
    vx = vy = against = 0.0
    for (ox, oy), m in zip(others, margins, strict=False):  # margins may be endless zeros
        dr_j, alpha_j = (dr, alpha) if m == 0.0 else (dr + m, logit / (dr + m))
        dx = x - ox
        dy = y - oy
        d = math.hypot(dx, dy)
        if d < 2.0 * dr_j:
            # kappa * logistic(_scaled(alpha_j, dr_j - d)), written out (the loop's hot line)
            lim = _EXP_CAP / alpha_j
            z = alpha_j * min(max(dr_j - d, -lim), lim)
            e = math.exp(-abs(z))
            w = kappa * (1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e))
            vx += w * dx
            vy += w * dy
            push = w * (dx * tx + dy * ty)
            if push < 0.0:
                against -= push
    return vx, vy, against


def _dense(points, others, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    diff = points[:, None, :] - others[None, :, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    w = _weights(d, kappa, alpha, dr, cutoff)
    return np.einsum("nm,nmk->nk", w, diff)


def neighbor_pairs(
    points: ArrayLike, others: ArrayLike, cutoff: float
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs ``(i, j)`` with ``|points[i] - others[j]| < cutoff`` via the cell list.

    Pairs at distance 0 (a point that is also in ``others``) are included; eq 15 gives them zero.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    oth = np.asarray(others, dtype=float).reshape(-1, 2)
    i, j = _candidate_pairs(pts, oth, cutoff)
    diff = pts[i] - oth[j]
    keep = np.hypot(diff[:, 0], diff[:, 1]) < cutoff
    return i[keep], j[keep]


def _complex(xy: NDArray[np.float64]) -> NDArray[np.complex128]:
    """``(N, 2)`` points as ``x + i y`` (a view when they are contiguous)."""
    return np.ascontiguousarray(xy).view(np.complex128).reshape(-1)


def _candidate_pairs(pts, oth, cutoff) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """``(i, j)`` of every pair the cell list proposes (a superset of those within ``cutoff``)."""
    n, m = pts.shape[0], oth.shape[0]
    if n == 0 or m == 0:
        empty = np.empty(0, dtype=np.intp)
        return empty, empty
    pc, oc = _complex(pts), _complex(oth)
    g = cells.geometry(pc, oc, cutoff)
    s = _scratch(n, m, g, cross=True, block=n)
    q, o = cells.sort_cells(pc, g, s, "p", indexed=False), cells.sort_cells(oc, g, s, "o")
    low, count, owner = cells.full_runs(q, o, g, 0, n, s)
    ii, jj = cells.expand(low, count, owner)
    return q.order[ii], o.order[jj]


def _scratch(n: int, m: int, g: cells.Geometry, cross: bool,
             block: int | None = None) -> cells.Scratch:
    """The arrays of one cell-list evaluation: per point and per block of (``block``) queries
    (the pair arrays are :func:`_pair_sizes`)."""
    runs = 2 * cells.STRIPS + 1
    block = min(n, QUERY_BLOCK if block is None else block)
    sizes: dict[str, tuple[int, type]] = {
        "f1": (max(n, m), np.float64), "f2": (max(n, m), np.float64),
        "pkeys": (n, np.int64), "porder": (n, np.intp), "pxy": (n, np.complex128),
        "acc": (n, np.complex128),
        "q": (2 * runs * block, np.int64), "pos": (2 * runs * block, np.int64),
        "low": (runs * block, np.int64), "count": (runs * block, np.int64),
        "owner": (runs * block, np.int64),
    }
    if cross:
        sizes.update({"okeys": (m, np.int64), "oorder": (m, np.intp),
                      "oxy": (m, np.complex128)})
    if g.table:
        sizes["ostarts" if cross else "pstarts"] = (g.cells + 1, np.int64)
    return cells.Scratch(sizes, slot="cells")


def _pair_sizes(pairs: int) -> dict[str, tuple[int, type]]:
    """The arrays :func:`_pair_terms` fills for up to ``pairs`` candidates."""
    return {"d": (pairs, np.complex128),
            "dj": (pairs, np.complex128), "r2": (pairs, np.float64), "t": (pairs, np.float64),
            "ik": (pairs, np.int64), "jk": (pairs, np.int64)}


def pair_weights(d, kappa, alpha, dr) -> NDArray[np.float64]:
    """Eq 14 for distances below the cutoff ``2 dr``, in place: ``kappa / (1 + exp(alpha (d -
    dr)))``.

    There ``|alpha (d - dr)| < alpha dr = ln((kappa - eps)/eps)`` (eq 16), so the exponent
    cannot overflow while that logit is below 700; otherwise the saturated form of
    :func:`_weights` is used. Equal to it to rounding (a few units in the last place).
    """
    if alpha * dr > _EXP_CAP:
        d[:] = kappa * logistic(_scaled(alpha, dr - d))
        return d
    d -= dr
    d *= alpha
    np.exp(d, out=d)
    d += 1.0
    return np.divide(kappa, d, out=d)


def _pair_terms(q: cells.Cells, o: cells.Cells, low, count, owner, total: int,
                s: cells.Scratch, kappa, alpha, dr, cutoff):
    """Eq 15's terms of the candidates of the runs that are closer than ``cutoff``:
    ``(ii, jj, f)``, ``f = S_avoid(d) (p_i - p_j)`` as ``x + i y``, ``i`` a sorted query and
    ``j`` a sorted other.

    A squared-distance prefilter keeps a superset (a far pair's square may overflow to inf,
    which fails it); pairs within a few units in the last place of the cutoff are decided by
    ``hypot``, as on the dense path, so every path keeps exactly the same pairs.
    """
    ii, jj = cells.expand(low, count, owner)
    d = q.xy.take(ii, out=s["d"][:total], mode="clip")
    d -= o.xy.take(jj, out=s["dj"][:total], mode="clip")
    r2, t = s["r2"][:total], s["t"][:total]
    with np.errstate(over="ignore"):
        np.multiply(d.real, d.real, out=r2)
        np.multiply(d.imag, d.imag, out=t)
        r2 += t
    keep = np.flatnonzero(r2 < cutoff * cutoff * (1.0 + 1e-12))
    n = keep.shape[0]
    ik = ii.take(keep, out=s["ik"][:n], mode="clip")
    jk = jj.take(keep, out=s["jk"][:n], mode="clip")
    f = d.take(keep, out=s["dj"][:n], mode="clip")
    dist = r2.take(keep, out=t[:n], mode="clip")
    drop = None
    if n and dist.max() >= cutoff * cutoff * (1.0 - 1e-12):
        edge = np.flatnonzero(dist >= cutoff * cutoff * (1.0 - 1e-12))
        drop = edge[np.hypot(f.real[edge], f.imag[edge]) >= cutoff]
    np.sqrt(dist, out=dist)
    w = pair_weights(dist, kappa, alpha, dr)
    if drop is not None:
        w[drop] = 0.0
    f *= w
    return ik, jk, f


def _each_block(n: int, runs, evaluate) -> None:
    """``evaluate(*runs(b0, b1), total, scratch)`` over the queries in blocks of
    :data:`QUERY_BLOCK`, a block whose ``total`` candidates overflow :data:`PAIR_BLOCK` halved;
    ``scratch`` holds the pair arrays (one lone query with more gets its own)."""
    todo = [(b0, min(n, b0 + QUERY_BLOCK)) for b0 in range(0, n, QUERY_BLOCK)][::-1]
    capacity, pairs = 0, None
    while todo:
        b0, b1 = todo.pop()
        low, count, owner = runs(b0, b1)
        total = int(count.sum())
        if total > PAIR_BLOCK and b1 - b0 > 1:
            mid = (b0 + b1) // 2
            todo += [(mid, b1), (b0, mid)]
            continue
        if total > capacity:
            capacity = max(total, PAIR_BLOCK if n > QUERY_BLOCK else 0)
            pairs = cells.Scratch(_pair_sizes(capacity),
                                  slot="pairs" if capacity <= PAIR_BLOCK else None)
        if total:
            evaluate(low, count, owner, total, pairs)


def _grid_self(points, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    """A swarm avoiding itself: each pair found once (:func:`cells.half_runs`), its eq 15 term
    added to the one robot and subtracted from the other (eq 15 is antisymmetric)."""
    pc = _complex(points)
    g = cells.geometry(pc, None, cutoff)
    s = _scratch(pc.shape[0], 0, g, cross=False)
    c = cells.sort_cells(pc, g, s, "p")
    acc = s["acc"]
    acc[:] = 0.0

    def evaluate(low, count, owner, total, own):
        ii, jj, f = _pair_terms(c, c, low, count, owner, total, own, kappa, alpha, dr, cutoff)
        np.add.at(acc, ii, f)
        np.subtract.at(acc, jj, f)

    _each_block(pc.shape[0], lambda b0, b1: cells.half_runs(c, g, b0, b1, s), evaluate)
    return _unsort(c.order, acc)


def swarm_pairs(points: NDArray[np.float64], reach: float):
    """Every pair of a swarm closer than ``reach``, each once, from the cell list (a hair more:
    a pair within a few units in the last place of ``reach`` may be kept too).

    Returns ``(order, ii, jj)``: ``order`` sorts the points by cell, ``ii`` and ``jj`` are
    positions in that sorted order (``ii`` a pair's earlier point in its strip's windows).
    The kept list of :class:`~companion.formation.pair_list.PairList` is built with it.
    """
    pc = _complex(points)
    n = pc.shape[0]
    empty = np.empty(0, dtype=np.intp)
    if n < 2:
        return np.arange(n, dtype=np.intp), empty, empty
    g = cells.geometry(pc, None, reach)
    s = _scratch(n, 0, g, cross=False)
    c = cells.sort_cells(pc, g, s, "p")
    found = []
    limit = reach * reach * (1.0 + 1e-12)

    def evaluate(low, count, owner, total, own):
        ii, jj = cells.expand(low, count, owner)
        d = c.xy[ii] - c.xy[jj]
        with np.errstate(over="ignore"):
            keep = d.real * d.real + d.imag * d.imag < limit
        found.append((ii[keep], jj[keep]))

    _each_block(n, lambda b0, b1: cells.half_runs(c, g, b0, b1, s), evaluate)
    order = c.order.copy()  # the cell list's arrays are the thread's, reused by the next call
    if not found:
        return order, empty, empty
    return order, np.concatenate([f[0] for f in found]), np.concatenate([f[1] for f in found])


def _grid_cross(points, others, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    """Points avoiding other points (obstacles, a subset): every candidate of every point."""
    pc, oc = _complex(points), _complex(others)
    g = cells.geometry(pc, oc, cutoff)
    s = _scratch(pc.shape[0], oc.shape[0], g, cross=True)
    q, o = cells.sort_cells(pc, g, s, "p", indexed=False), cells.sort_cells(oc, g, s, "o")
    acc = s["acc"]
    acc[:] = 0.0

    def evaluate(low, count, owner, total, own):
        ii, _, f = _pair_terms(q, o, low, count, owner, total, own, kappa, alpha, dr, cutoff)
        np.add.at(acc, ii, f)

    _each_block(pc.shape[0], lambda b0, b1: cells.full_runs(q, o, g, b0, b1, s), evaluate)
    return _unsort(q.order, acc)


def _unsort(order, acc) -> NDArray[np.float64]:
    out = np.empty(order.shape[0], dtype=np.complex128)
    out[order] = acc
    return out.view(np.float64).reshape(-1, 2)


def _same(a: NDArray, b: NDArray) -> bool:
    """``a`` and ``b`` hold the same points (the same memory, or equal values)."""
    if a.shape != b.shape:
        return False
    if a.ctypes.data == b.ctypes.data and a.strides == b.strides:
        return True
    return bool(np.array_equal(a, b))


def _grid(points, others, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    if _same(points, others):
        return _grid_self(points, kappa, alpha, dr, cutoff)
    return _grid_cross(points, others, kappa, alpha, dr, cutoff)


def avoidance_vector(
    points: ArrayLike,
    others: ArrayLike,
    params: FormationParams,
    kappa: float | None = None,
    dr: float | None = None,
) -> NDArray[np.float64]:
    """Eq 15 summed over ``others`` with the weight of eq 14 (corrected) and slope of eq 16.

    ``points`` ``(N, 2)`` (or ``(2,)``), ``others`` ``(M, 2)`` world metres. ``kappa`` and ``dr``
    override ``params.kappa`` / ``params.dr_avoid`` (static obstacles); ``eps`` is the params'.
    Neighbours at or beyond ``2 dr`` are skipped; one at distance 0 (the point itself) adds
    nothing. Returns ``(N, 2)`` (``(2,)`` for a single point), not normalised.
    """
    pts = np.asarray(points, dtype=float)
    single = pts.ndim == 1
    pts = pts.reshape(-1, 2)
    oth = np.asarray(others, dtype=float).reshape(-1, 2)
    k = params.kappa if kappa is None else float(kappa)
    dr_ = params.dr_avoid if dr is None else float(dr)
    alpha = avoid_slope(k, dr_, params.eps)
    cutoff = 2.0 * dr_
    n, m = pts.shape[0], oth.shape[0]
    if single and m <= SMALL_NEIGHBORS:
        vx, vy = avoid_one(float(pts[0, 0]), float(pts[0, 1]), oth.tolist(), k, alpha, dr_)
        return np.array((vx, vy))
    if n == 0 or m == 0:
        out = np.zeros((n, 2))
    elif n * m <= DENSE_MAX_PAIRS:
        out = _dense(pts, oth, k, alpha, dr_, cutoff)
    else:
        out = _grid(pts, oth, k, alpha, dr_, cutoff)
    return out[0] if single else out
