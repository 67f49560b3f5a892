"""Shared strategies and references for the formation field tests."""

from __future__ import annotations

import contextlib
import warnings

import numpy as np
from hypothesis import strategies as st

from companion.formation import FormationParams


@contextlib.contextmanager
def strict_numerics():
    """Every numpy warning is an error; overflow, division by zero and invalid ops raise.

    Underflow (a far tail rounding to 0) is benign and numpy never reports it by default.
    """
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            yield


@st.composite
def formation_params(draw) -> FormationParams:
    """Plausible formations: rings of 1-100 m, axis ratios 0.2-5, eps 1e-6..1e-2."""
    eps = draw(st.floats(1e-6, 1e-2))
    return FormationParams(
        r_star=draw(st.floats(1.0, 100.0)),
        gamma=draw(st.floats(0.2, 5.0)),
        kappa=draw(st.floats(0.1, 10.0)),
        dr_in=draw(st.floats(0.2, 20.0)),
        dr_out=draw(st.floats(0.2, 20.0)),
        dr_avoid=draw(st.floats(0.2, 20.0)),
        eps=eps,
    )


seeds = st.integers(0, 2**32 - 1)


def random_points(seed: int, n: int, scale: float = 300.0) -> np.ndarray:
    """``n`` points mixing uniform, log-spread (near and far) and on-axis coordinates."""
    rng = np.random.default_rng(seed)
    pts = rng.uniform(-scale, scale, (n, 2))
    k = n // 3
    pts[:k] *= 10.0 ** rng.uniform(-6, 3, (k, 1))
    pts[k : k + n // 6, rng.integers(2)] = 0.0
    return pts


coords = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)
headings = st.floats(-10.0, 10.0, allow_nan=False, allow_infinity=False)


def rot(theta: float) -> np.ndarray:
    c, s = np.cos(theta), np.sin(theta)
    return np.array([[c, -s], [s, c]])


def inward_normal_world(points, center, heading, gamma) -> np.ndarray:
    """Reference ``G+`` (eq 2 direction) straight from the formula, rotated to the world."""
    d = np.asarray(points, float) - np.asarray(center, float)
    c, s = np.cos(heading), np.sin(heading)
    xr = c * d[:, 0] + s * d[:, 1]
    yr = -s * d[:, 0] + c * d[:, 1]
    g = -np.column_stack((xr, gamma**2 * yr))
    g /= np.abs(g).max(axis=1)[:, None]
    g /= np.linalg.norm(g, axis=1)[:, None]
    return g @ rot(heading).T


def dense_avoidance(points, others, kappa, dr, eps) -> np.ndarray:
    """Reference eq 15 sum, all pairs, with the 2*dr cutoff, written from the printed formulas."""
    pts = np.asarray(points, float)
    oth = np.asarray(others, float)
    alpha = np.log((kappa - eps) / eps) / dr
    out = np.zeros_like(pts)
    for j in range(oth.shape[0]):
        diff = pts - oth[j]
        d = np.sqrt((diff**2).sum(axis=1))
        z = np.clip(alpha * (d - dr), -700, 700)
        w = np.where(d < 2 * dr, kappa / (1.0 + np.exp(z)), 0.0)
        out += w[:, None] * diff
    return out


def dense_hypot_avoidance(points, others, kappa, dr, eps) -> np.ndarray:
    """Reference eq 15 sum over every pair with ``hypot(d) < 2 dr`` (the library's rule for the
    cutoff, so pairs at exactly the cutoff are decided alike), eq 14's weight
    ``kappa / (1 + exp(alpha (d - dr)))`` with eq 16's slope."""
    pts = np.asarray(points, float).reshape(-1, 2)
    oth = np.asarray(others, float).reshape(-1, 2)
    alpha = np.log((kappa - eps) / eps) / dr
    out = np.zeros_like(pts)
    for j in range(oth.shape[0]):
        diff = pts - oth[j]
        d = np.hypot(diff[:, 0], diff[:, 1])
        with np.errstate(over="ignore"):
            w = np.where(d < 2 * dr, kappa / (1.0 + np.exp(alpha * (d - dr))), 0.0)
        out += w[:, None] * diff
    return out


def reference_formation(points, center, heading, params, tangential="rear", centering=0.0,
                        margin=0.0) -> np.ndarray:
    """``formation_vector`` step by step from the public limiting functions, as it was computed
    before the chunked path (issue 19): eq 3, eq 5, ``G+``, ``normal_weight``, the tangential
    factor (eq 10) times ``n_perp`` (eq 9), the second eq 12 rotated back."""
    from companion.formation import n_perp, normal_weight, sgn
    from companion.formation.field import _inward_normal

    p = np.asarray(points, float).reshape(-1, 2)
    c = np.asarray(center, float)
    phi = np.asarray(heading, float)
    cos, sin = np.cos(phi), np.sin(phi)
    dx = p[:, 0] - c[..., 0]
    dy = p[:, 1] - c[..., 1]
    xr = cos * dx + sin * dy
    yr = -sin * dx + cos * dy
    r = np.hypot(xr, params.gamma * yr)
    gx, gy = _inward_normal(xr, yr, params.gamma)
    normal = normal_weight(r, params, centering, margin)
    factor = {"rear": lambda: sgn(yr, params), "front": lambda: -sgn(yr, params),
              "cw": lambda: 1.0, "ccw": lambda: -1.0, "none": lambda: 0.0}[tangential]()
    tang = factor * n_perp(r, params)
    fx = normal * gx - tang * gy
    fy = normal * gy + tang * gx
    out = np.stack(np.broadcast_arrays(cos * fx - sin * fy, sin * fx + cos * fy), axis=-1)
    return out.reshape(-1, 2)
