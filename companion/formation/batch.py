"""The formation field of many points at once (docs/equations.md, eqs 2, 3, 5, 7-10, 12).

:func:`formation_rows` is the array path of
:func:`~companion.formation.field.formation_vector`: every element goes through the same
floating-point operations in the same order as the step-by-step functions
(:func:`~companion.formation.limiting.s_in`, ``s_out``, ``n_perp``, ``sgn``), so the results
are bit-identical to them (tests/formation). What differs is only the bookkeeping: the points
are taken in chunks of :data:`CHUNK` (each temporary then stays in cache and is reused by the
allocator instead of being mapped afresh), the two logistics of eqs 7 and 8 share one pass over
a stacked array, operations write in place, and the ``where`` guards of the inward normal are
skipped when no point needs them.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import NDArray

if TYPE_CHECKING:
    from companion.formation.field import FieldConstants

#: points per chunk (about 32 KiB per temporary)
CHUNK = 4096

Normal = Callable[[NDArray[np.float64], NDArray[np.float64]], NDArray[np.float64]]


@functools.lru_cache(maxsize=64)
def _band_stack(k: FieldConstants) -> tuple[NDArray[np.float64], ...]:
    """Per-row limits and slopes of the ``(2, N)`` stack of eqs 7 and 8 (read-only)."""
    arrays = (np.array(((-k.lim_in,), (-k.lim_out,))), np.array(((k.lim_in,), (k.lim_out,))),
              np.array(((k.alpha_in,), (k.alpha_out,))))
    for a in arrays:
        a.flags.writeable = False
    return arrays


def band_difference(r: NDArray[np.float64], k: FieldConstants) -> NDArray[np.float64]:
    """``S_in(r) - S_out(r)`` (eqs 7, 8): the saturated logistics of
    :mod:`~companion.formation.limiting` evaluated together on a ``(2, N)`` stack."""
    low, high, slope = _band_stack(k)
    z = np.empty((2,) + r.shape)
    np.subtract(r, k.inner, out=z[0])
    np.subtract(k.outer, r, out=z[1])
    np.maximum(z, low, out=z)  # np.clip(z, low, high), without its wrapper
    np.minimum(z, high, out=z)
    z *= slope
    e = np.abs(z)
    np.negative(e, out=e)
    np.exp(e, out=e)
    t = e + 1.0
    s = np.where(z >= 0, np.divide(1.0, t), np.divide(e, t, out=e))
    return np.subtract(s[0], s[1], out=t[0])


def _tangent(r, yr, k: FieldConstants, tangential: str) -> NDArray[np.float64] | float:
    """``T * N_perp(r)`` of the second eq 12 (eq 9; ``T`` from eq 10 or the mode)."""
    if tangential == "none":
        return 0.0
    t = np.abs(r - k.r_star)
    np.minimum(t, k.perp_cap, out=t)
    g = np.multiply(-k.alpha_perp, t)
    g *= t
    n_perp = np.exp(g, out=g)
    if tangential == "cw":
        return n_perp
    if tangential == "ccw":
        return np.multiply(-1.0, n_perp, out=n_perp)
    z = np.maximum(yr, -k.lim_sgn)
    np.minimum(z, k.lim_sgn, out=z)
    z *= k.half_perp
    factor = np.tanh(z, out=z)
    if tangential == "rear":
        np.negative(factor, out=factor)  # SGN(y_r) = -tanh(alpha_perp y_r / 2)
    factor *= n_perp
    return factor


def _inward_normal(xr, yr, gamma: float) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G+`` (eq 2, direction only) exactly as ``field._inward_normal`` computes it."""
    m = np.maximum(np.abs(xr), np.abs(yr))
    if m.size and m.min() > 0:
        ux = xr / m
        uy = np.divide(yr, m, out=m)
    else:
        at_centre = m == 0
        scale = np.where(at_centre, 1.0, m)
        ux = np.where(at_centre, 1.0, xr / scale)
        uy = yr / scale
    g2 = gamma * gamma
    if gamma <= 1.0:
        nx, ny = ux, np.multiply(g2, uy, out=uy)
    else:
        nx, ny = np.divide(ux, g2, out=ux), uy
    norm = np.hypot(nx, ny)
    if not (norm.size and norm.min() > 0):
        norm = np.where(norm > 0, norm, 1.0)
    gx = np.divide(nx, norm, out=nx)
    gy = np.divide(ny, norm, out=ny)
    return np.negative(gx, out=gx), np.negative(gy, out=gy)


def _chunk(x, y, cx, cy, cos, sin, k: FieldConstants, tangential: str,
           normal_fn: Normal | None, out_x, out_y) -> None:
    """One chunk of the second eq 12, written to ``out_x``/``out_y`` (world frame)."""
    dx = x - cx
    dy = y - cy
    xr = cos * dx
    xr += sin * dy  # eq 3
    yr = -sin * dx
    yr += cos * dy
    r = np.hypot(xr, k.gamma * yr)  # eq 5
    gx, gy = _inward_normal(xr, yr, k.gamma)
    d = band_difference(r, k)
    normal = d if normal_fn is None else normal_fn(r, d)
    tang = _tangent(r, yr, k, tangential)
    fx = normal * gx
    fx -= tang * gy
    fy = np.multiply(normal, gy, out=gy)
    fy += tang * gx
    np.subtract(cos * fx, sin * fy, out=out_x)
    np.add(sin * fx, cos * fy, out=out_y)


def formation_rows(points: NDArray[np.float64], cx, cy, cos, sin, k: FieldConstants,
                   tangential: str, normal_fn: Normal | None = None) -> NDArray[np.float64]:
    """The formation field ``(N', 2)`` of ``points`` ``(N, 2)`` around centre ``(cx, cy)`` with
    heading ``(cos(phi), sin(phi))``, ``k`` the params' constants (eqs 7-13). Each of the four
    is a scalar or an ``(N,)`` array; other shapes broadcast (the result then has their
    broadcast shape, computed in one piece). ``normal_fn(r, d)`` replaces the weight
    ``d = S_in - S_out`` of ``G+`` (the centring spring), None keeps it."""
    x, y = points[:, 0], points[:, 1]
    n = x.shape[0]
    parts = (cx, cy, cos, sin)
    if all(np.ndim(v) == 0 or np.shape(v) == (n,) for v in parts):
        out = np.empty((n, 2))
        for b0 in range(0, n, CHUNK) if n else (0,):
            b1 = min(n, b0 + CHUNK)
            cut = [v if np.ndim(v) == 0 else v[b0:b1] for v in parts]
            _chunk(x[b0:b1], y[b0:b1], *cut, k, tangential, normal_fn,
                   out[b0:b1, 0], out[b0:b1, 1])
        return out
    out = np.empty(np.broadcast_shapes(x.shape, *(np.shape(v) for v in parts)) + (2,))
    _chunk(x, y, cx, cy, cos, sin, k, tangential, normal_fn, out[..., 0], out[..., 1])
    return out
