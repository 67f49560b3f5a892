"""Avoidance of other swarm members and obstacles (docs/equations.md, eqs 13-16).

    v_avoid(p) = sum_j S_avoid(|p - p_j|) (p - p_j)          (eq 15 summed, eq 14 corrected)

Only neighbours closer than the cutoff ``2 dR_avoid`` are summed: a farther one contributes less
than ``2 eps dR_avoid`` (for ``ln((kappa - eps)/eps) > 2``, true of any practical tuning). The
cutoff is applied on every code path, so the result never depends on which path ran:

* small problems (``N * M <= 4096``): a dense all-pairs evaluation;
* larger ones: a uniform-grid spatial hash with cell size = cutoff, in plain numpy. The others'
  cells are sorted by key ``(cx, cy)``; for each point the three cell rows ``cx - 1 .. cx + 1``
  each give one contiguous key range ``(cx + i, cy - 1) .. (cx + i, cy + 1)``, found with
  ``searchsorted``. Cost ``O((N + M) log M + pairs)``, i.e. ``O(N k)`` for ``k`` neighbours.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.formation.limiting import _EXP_CAP, _scaled, logistic
from companion.formation.params import FormationParams, avoid_slope

DENSE_MAX_PAIRS = 4096
#: one point with at most this many others takes the plain-math path (:func:`avoid_one`)
SMALL_NEIGHBORS = 64
#: queries per block of the grid path (its candidate arrays then stay in cache)
GRID_BLOCK = 4096
# Cell indices are clipped to +-_CELL_CLIP so keys fit in int64. Clipping is monotone and
# 1-Lipschitz, so two points within the cutoff still land in the same or adjacent cells; very
# distant points merely share edge cells (correct, only slower).
_CELL_CLIP = 2**28
_KEY_OFFSET = _CELL_CLIP + 2
_KEY_WIDTH = 2**30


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
    if margins is None:
        margins = itertools.repeat(0.0)
    elif len(margins) != len(others):
        raise ValueError(f"{len(margins)} margins for {len(others)} neighbours")
    elif logit is None:
        raise ValueError("margins need the logit ln((kappa - eps)/eps) of eq 16")
    vx = vy = 0.0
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
    return vx, vy


def _dense(points, others, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    diff = points[:, None, :] - others[None, :, :]
    d = np.hypot(diff[..., 0], diff[..., 1])
    w = _weights(d, kappa, alpha, dr, cutoff)
    return np.einsum("nm,nmk->nk", w, diff)


def _cells(xy: NDArray[np.float64], cutoff: float) -> NDArray[np.int64]:
    lim = _CELL_CLIP * cutoff
    return np.floor(np.clip(xy, -lim, lim) / cutoff).astype(np.int64)


def _keys(cx: NDArray[np.int64], cy: NDArray[np.int64]) -> NDArray[np.int64]:
    return (cx + _KEY_OFFSET) * _KEY_WIDTH + (cy + _KEY_OFFSET)


def neighbor_pairs(
    points: ArrayLike, others: ArrayLike, cutoff: float
) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Index pairs ``(i, j)`` with ``|points[i] - others[j]| < cutoff`` via the grid hash.

    Pairs at distance 0 (a point that is also in ``others``) are included; eq 15 gives them zero.
    """
    pts = np.asarray(points, dtype=float).reshape(-1, 2)
    oth = np.asarray(others, dtype=float).reshape(-1, 2)
    i, j = _candidate_pairs(pts, oth, cutoff)
    diff = pts[i] - oth[j]
    keep = np.hypot(diff[:, 0], diff[:, 1]) < cutoff
    return i[keep], j[keep]


def _candidate_pairs(pts, oth, cutoff) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """All ``(i, j)`` whose cells are adjacent (a superset of the pairs within ``cutoff``)."""
    lo, hi, porder, oorder = _cell_ranges(pts, oth, cutoff)
    ii, jj = _expand(lo, hi)
    return porder[ii], oorder[jj]


def _sorted_cells(xy, cutoff) -> tuple[NDArray[np.int64], NDArray[np.intp], NDArray[np.int64]]:
    """Cells of ``xy``, the order that sorts their keys, and the sorted keys."""
    c = _cells(xy, cutoff)
    key = _keys(c[:, 0], c[:, 1])
    order = np.argsort(key, kind="stable")
    return c[order], order, key[order]


def _cell_ranges(pts, oth, cutoff):
    """The grid hash: ``(lo, hi, porder, oorder)``. Query ``pts[porder][i]`` (sorted by cell)
    has its candidates at ``oth[oorder][lo[i, r]:hi[i, r]]`` for the three cell rows ``r``.

    Sorted queries make the binary searches walk the keys in order (several times faster than
    random queries) and keep every gather local. A swarm avoiding itself is sorted once.
    """
    oc, oorder, skey = _sorted_cells(oth, cutoff)
    if pts.shape == oth.shape and np.array_equal(pts, oth):
        pc, porder = oc, oorder
    else:
        pc, porder, _ = _sorted_cells(pts, cutoff)
    rows = np.arange(-1, 2)
    cx = pc[:, 0:1] + rows[None, :]
    lo = np.searchsorted(skey, _keys(cx, pc[:, 1:2] - 1), side="left")
    hi = np.searchsorted(skey, _keys(cx, pc[:, 1:2] + 1), side="right")
    return lo, hi, porder, oorder


def _expand(lo, hi) -> tuple[NDArray[np.intp], NDArray[np.intp]]:
    """Candidate pairs ``(ii, jj)`` of the ranges: ``ii`` the query row, non-decreasing."""
    count = (hi - lo).ravel()
    total = int(count.sum())
    ii = np.repeat(np.arange(lo.shape[0]), (hi - lo).sum(axis=1))
    # Within a run of ``count`` candidates the others' index counts up from ``lo``.
    start = lo.ravel() - (np.cumsum(count) - count)
    jj = np.repeat(start, count) + np.arange(total)
    return ii, jj


def _grid(points, others, kappa, alpha, dr, cutoff) -> NDArray[np.float64]:
    lo, hi, porder, oorder = _cell_ranges(points, others, cutoff)
    sp = points[porder]
    so = others[oorder]
    ox, oy = so[:, 0].copy(), so[:, 1].copy()
    n = points.shape[0]
    out_sorted = np.empty((n, 2))
    # Blocks of neighbouring queries keep the candidate arrays in cache (linear growth in N).
    for b0 in range(0, n, GRID_BLOCK):
        b1 = min(n, b0 + GRID_BLOCK)
        ii, jj = _expand(lo[b0:b1], hi[b0:b1])
        dx = sp[b0:b1, 0][ii] - ox[jj]
        dy = sp[b0:b1, 1][ii] - oy[jj]
        # Box prefilter (no squares, so no overflow): only the survivors get distances/weights.
        near = np.flatnonzero((np.abs(dx) < cutoff) & (np.abs(dy) < cutoff))
        ii, dx, dy = ii[near], dx[near], dy[near]
        d = np.hypot(dx, dy)
        w = _weights(d, kappa, alpha, dr, cutoff)
        out_sorted[b0:b1, 0] = np.bincount(ii, weights=w * dx, minlength=b1 - b0)
        out_sorted[b0:b1, 1] = np.bincount(ii, weights=w * dy, minlength=b1 - b0)
    out = np.empty((n, 2))
    out[porder] = out_sorted
    return out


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
