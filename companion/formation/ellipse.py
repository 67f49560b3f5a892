"""The ellipse that encloses a convoy (paper section 4; docs/equations.md, "Shape").

The convoy lead broadcasts an ellipse (centre, orientation ``phi``, semi-axes ``a`` along the
direction of travel and ``b`` across it); the protecting swarm flies the ring of eq 4/5 with
``R* = a`` and ``gamma = a/b`` (:meth:`Ellipse.params`). Strung out along a road the convoy gives
an elongated ellipse; bunched up in a turn, a nearly circular one.

Method of :func:`enclosing_ellipse` (orientation fixed by ``heading``):

1. Rotate the points into the heading frame (eq 3 about the origin). The centre is the midpoint
   of their bounding box there (exact for symmetric convoys; a practical choice otherwise).
2. Replace each point by the vertices of a regular 32-gon circumscribed about its clearance
   disc (circumradius ``clearance / cos(pi/32)``, 0.5 % larger): an ellipse holding those
   vertices holds the polygons' hull, hence every disc.
3. With the centre fixed, "holds ``(x_i, y_i)``" is linear in ``(A, B) = (1/a^2, 1/b^2)``:
   ``A x_i^2 + B y_i^2 <= 1``; ``a >= min_semi_axis`` adds ``A <= 1/m^2`` and ``B <= 1/m^2``.
   Minimal area ``pi a b`` means maximal ``log A + log B``, a strictly concave function on a
   polygon; its maximum is either a vertex (a crossing of two constraint lines) or the tangent
   point ``(1/(2 x_i^2), 1/(2 y_i^2))`` inside one edge. Only the Pareto-maximal
   ``(x_i^2, y_i^2)`` can be active, and of those only the upper-right convex hull bounds the
   polygon, so the candidates are the hull points' tangent points and the crossings of
   consecutive hull points; the best one that meets every constraint is taken: this is the
   smallest-area ellipse of that orientation and centre, not a bounding-box heuristic.

A convoy of a few trucks (:data:`SMALL_CONVOY`) is computed on plain floats, a larger one on
arrays; both build the same Pareto front, hence the same ellipse.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.formation.field import REAL
from companion.formation.params import FormationParams

_POLYGON_SIDES = 32
# The first quadrant's vertices (angles 0 .. 90 degrees); the other quadrants are its exact
# mirror images, so a vertex and its reflection have coordinates of exactly equal magnitude.
_QUARTER_ANGLES = np.arange(_POLYGON_SIDES // 4 + 1) * (2.0 * np.pi / _POLYGON_SIDES)
_QC = np.cos(_QUARTER_ANGLES)
_QS = np.sin(_QUARTER_ANGLES)
# cos(pi/2) rounds to 6e-17, not 0: the 90 degree vertex would lean right, so its mirror image in
# the second quadrant would be missing and the two paths' fronts could differ by a rounding.
_QC[-1] = 0.0
_POLYGON_COS = np.concatenate((_QC, -_QC[-2::-1], -_QC[1:], _QC[-2:0:-1]))
_POLYGON_SIN = np.concatenate((_QS, _QS[-2::-1], -_QS[1:], -_QS[-2:0:-1]))
_QUARTER = tuple(zip(_QC.tolist(), _QS.tolist(), strict=True))
_POLYGON_CIRCUMRADIUS = 1.0 / math.cos(math.pi / _POLYGON_SIDES)
#: up to this many points the ellipse is computed on plain floats (numpy's per-call overhead
#: would dominate); beyond it on arrays. Both give the same front, hence the same ellipse.
SMALL_CONVOY = 16


@dataclass(frozen=True)
class Ellipse:
    """An oriented ellipse: ``center`` (2,) world metres, ``heading`` (rad CCW from east) of its
    ``a`` axis, semi-axes ``a`` (along ``heading``) and ``b`` (across it), metres."""

    center: NDArray[np.float64]
    heading: float
    a: float
    b: float

    def params(self, base: FormationParams) -> FormationParams:
        """``FormationParams.from_axes(a, b)`` with ``base``'s ``kappa``, widths and ``eps``:
        ``R* = a``, ``gamma = a/b`` (eq 5), the rest of ``base`` as it is."""
        a, b = float(self.a), float(self.b)
        for name, value in (("a (r_star)", a), ("b", b)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and positive, got {value!r}")
        return base.with_ring(a, a / b)

    def normalized_radius(self, points: ArrayLike) -> NDArray[np.float64]:
        """``sqrt((x_r/a)^2 + (y_r/b)^2)`` for ``points`` (N, 2): at most 1 inside the ellipse."""
        pts = np.asarray(points, dtype=float).reshape(-1, 2) - self.center
        c, s = np.cos(self.heading), np.sin(self.heading)
        xr = c * pts[:, 0] + s * pts[:, 1]
        yr = -s * pts[:, 0] + c * pts[:, 1]
        return np.hypot(xr / self.a, yr / self.b)


def _pareto(xx: NDArray[np.float64], yy: NDArray[np.float64]) -> NDArray[np.intp]:
    """Indices of the pairs ``(xx, yy)`` not dominated by another (both coordinates >=)."""
    order = np.lexsort((-yy, -xx))
    ys = yy[order]
    prev_max = np.maximum.accumulate(np.concatenate(([-np.inf], ys[:-1])))
    return order[ys > prev_max]


def _best_axes(xx: list[float], yy: list[float]) -> tuple[float, float, float]:
    """Step 3 of the module docstring on the Pareto front ``(xx, yy)`` (x decreasing, y
    increasing): the feasible ``(A, B)`` of largest ``A B`` and the load ``max(A x + B y)``.

    Only the front's upper-right convex hull bounds the polygon of feasible ``(A, B)``: each hull
    point's line is one edge and consecutive hull points cross at its vertices. So the
    candidates are those vertices and the hull points' tangent points: O(front) of them instead
    of O(front^2). They are tried from the largest ``A B`` down and the first one that meets every
    constraint (to a relative slack of 1e-9) wins, which is the best feasible candidate.
    """
    hull: list[int] = []
    for k in range(len(xx)):
        while len(hull) >= 2:
            o, m = hull[-2], hull[-1]
            turn = (xx[m] - xx[o]) * (yy[k] - yy[o]) - (yy[m] - yy[o]) * (xx[k] - xx[o])
            if turn > 0:
                break
            hull.pop()
        hull.append(k)
    cands: list[tuple[float, float, float]] = []
    for k in hull:
        if xx[k] > 0 and yy[k] > 0:
            ta, tb = 0.5 / xx[k], 0.5 / yy[k]
            cands.append((ta * tb, ta, tb))
    for k, m in zip(hull, hull[1:], strict=False):
        det = xx[k] * yy[m] - xx[m] * yy[k]
        if det != 0:
            va = (yy[m] - yy[k]) / det
            vb = (xx[k] - xx[m]) / det
            if va > 0 and vb > 0:
                cands.append((va * vb, va, vb))
    cands.sort(key=_first, reverse=True)
    pairs = list(zip(xx, yy, strict=True))
    limit = 1.0 + 1e-9
    for _, ca, cb in cands:
        load = -math.inf
        for x, y in pairs:
            v = ca * x + cb * y
            if v > load:
                load = v
                if load > limit:
                    break
        if load <= limit:
            return ca, cb, max(1.0, load)
    raise ValueError("no feasible ellipse (degenerate input)")


def _first(cand: tuple[float, float, float]) -> float:
    return cand[0]


def _front_array(pts: NDArray[np.float64], c: float, s: float, clearance: float, m2: float):
    """Steps 1-3 up to the Pareto front, on arrays: ``(mx, my, front xx, front yy)``."""
    xr = c * pts[:, 0] + s * pts[:, 1]
    yr = -s * pts[:, 0] + c * pts[:, 1]
    mx = 0.5 * (xr.min() + xr.max())
    my = 0.5 * (yr.min() + yr.max())
    x = xr - mx
    y = yr - my
    if clearance > 0:
        rad = clearance * _POLYGON_CIRCUMRADIUS
        x = (x[:, None] + rad * _POLYGON_COS[None, :]).ravel()
        y = (y[:, None] + rad * _POLYGON_SIN[None, :]).ravel()
    xx = np.concatenate((x * x, [m2, 0.0]))
    yy = np.concatenate((y * y, [0.0, m2]))
    front = _pareto(xx, yy)
    return float(mx), float(my), xx[front].tolist(), yy[front].tolist()


def _front_small(pts: list, c: float, s: float, clearance: float, m2: float):
    """:func:`_front_array` on plain floats, for a few points.

    Of each clearance polygon only the quarter facing away from the centre is kept (9 of 32
    vertices): a vertex on the other side has a mirror image in that quarter with ``|x|`` and
    ``|y|`` at least as large (exactly, the polygon being mirror-symmetric), so it is dominated
    and could not be on the front. That quarter's vertices are ``(|x| + rad cos t, |y| + rad sin
    t)`` up to signs, which squaring removes: rounding is symmetric, so the squares are exactly
    the array path's. A point whose ``(|x|, |y|)`` is dominated by another's (or equal to it)
    adds nothing either: rounding is monotone, so each of its vertices is dominated by (or equal
    to) the other's vertex at the same angle. The front, hence the ellipse, is the array path's.
    """
    xr = [c * px + s * py for px, py in pts]
    yr = [-s * px + c * py for px, py in pts]
    mx = 0.5 * (min(xr) + max(xr))
    my = 0.5 * (min(yr) + max(yr))
    corners = [(abs(xk - mx), abs(yk - my)) for xk, yk in zip(xr, yr, strict=True)]
    pairs: list[tuple[float, float]] = [(m2, 0.0), (0.0, m2)]
    add = pairs.append
    if clearance > 0:
        rad = clearance * _POLYGON_CIRCUMRADIUS
        quarter = [(rad * qc, rad * qs) for qc, qs in _QUARTER]
        # |x| decreasing (ties: |y| decreasing): a corner is dominated unless it raises |y|
        corners.sort(reverse=True)
        top = -math.inf
        for ax, ay in corners:
            if ay > top:
                top = ay
                for qx, qy in quarter:
                    vx = ax + qx
                    vy = ay + qy
                    add((vx * vx, vy * vy))
    else:
        for ax, ay in corners:
            add((ax * ax, ay * ay))
    # x decreasing (ties: y decreasing), then keep each pair that raises the best y so far
    pairs.sort(reverse=True)
    fx: list[float] = []
    fy: list[float] = []
    best = -math.inf
    for px, py in pairs:
        if py > best:
            fx.append(px)
            fy.append(py)
            best = py
    return mx, my, fx, fy


def _small_points(points: object) -> list[tuple[float, float]] | None:
    """A list or tuple of at most :data:`SMALL_CONVOY` finite ``(x, y)`` reals as floats, else
    None (the array path then validates and reports)."""
    if not isinstance(points, list | tuple) or not 0 < len(points) <= SMALL_CONVOY:
        return None
    out = []
    for q in points:
        if (type(q) is not tuple and type(q) is not list) or len(q) != 2:
            return None
        x, y = q
        if type(x) is not float or type(y) is not float:
            if not (isinstance(x, REAL) and isinstance(y, REAL)):
                return None
            x, y = float(x), float(y)
        if not (math.isfinite(x) and math.isfinite(y)):
            return None
        out.append((x, y))
    return out


def enclosing_ellipse(
    points: ArrayLike, heading: float, clearance: float, min_semi_axis: float
) -> Ellipse:
    """The smallest-area ellipse with orientation ``heading`` and centre at the midpoint of the
    points' heading-frame bounding box that contains a disc of radius ``clearance`` around every
    point, with both semi-axes at least ``min_semi_axis`` (see the module docstring).

    ``points`` (K, 2) world metres, K >= 1; ``clearance >= 0``; ``min_semi_axis > 0``.
    """
    small = _small_points(points)
    pts = np.asarray(points, dtype=float).reshape(-1, 2) if small is None else None
    heading = float(heading)
    clearance = float(clearance)
    min_semi_axis = float(min_semi_axis)
    if pts is not None and pts.shape[0] == 0:
        raise ValueError("points must hold at least one point")
    if pts is not None and not np.isfinite(pts).all():
        raise ValueError("points must be finite")
    if not math.isfinite(heading):
        raise ValueError(f"heading must be finite, got {heading!r}")
    if not (math.isfinite(clearance) and clearance >= 0):
        raise ValueError(f"clearance must be finite and >= 0, got {clearance!r}")
    if not (math.isfinite(min_semi_axis) and min_semi_axis > 0):
        raise ValueError(f"min_semi_axis must be finite and positive, got {min_semi_axis!r}")

    c, s = math.cos(heading), math.sin(heading)
    m2 = min_semi_axis * min_semi_axis
    if small is not None:
        mx, my, fx, fy = _front_small(small, c, s, clearance, m2)
    elif pts.shape[0] <= SMALL_CONVOY:
        mx, my, fx, fy = _front_small(pts.tolist(), c, s, clearance, m2)
    else:
        mx, my, fx, fy = _front_array(pts, c, s, clearance, m2)
    ca, cb, scale = _best_axes(fx, fy)
    a = max(math.sqrt(scale / ca), min_semi_axis)
    b = max(math.sqrt(scale / cb), min_semi_axis)
    center = np.array([c * mx - s * my, s * mx + c * my])
    return Ellipse(center=center, heading=heading, a=a, b=b)
