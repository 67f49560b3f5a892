"""The limiting functions of the formation field (docs/equations.md, eqs 7-10 and 14).

All of them take arrays (any shape) and return arrays of the same shape. They are written so that
no finite input overflows: the logistic is evaluated through ``exp(-|z|)`` (never ``exp`` of a
large positive number), every exponent is saturated at 700 before it is formed (beyond that the
value is 0 or 1 to within 1e-304), and the Gaussian's distance is capped before squaring. So no
finite input overflows or underflows, and every output is finite.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.formation.params import FormationParams, avoid_slope

# Beyond this exponent exp(-x) is below 1e-304: capping there changes nothing representable.
_EXP_CAP = 700.0


def logistic(z: ArrayLike) -> NDArray[np.float64]:
    """``1/(1 + exp(-z))`` without overflow: ``exp`` only ever sees ``-|z|``."""
    z = np.asarray(z, dtype=float)
    e = np.exp(-np.abs(z))
    return np.where(z >= 0, 1.0 / (1.0 + e), e / (1.0 + e))


def _scaled(alpha: float, x: NDArray[np.float64]) -> NDArray[np.float64]:
    """``alpha * x`` saturated at ``+-_EXP_CAP`` (where the logistic is 0 or 1 to 1e-304).

    Clipping ``x`` before multiplying keeps ``alpha * x`` from overflowing for any finite input.
    """
    lim = _EXP_CAP / alpha
    return alpha * np.clip(x, -lim, lim)


def s_in(r: ArrayLike, p: FormationParams) -> NDArray[np.float64]:
    """Eq 7: ``S_in(r) = 1 - 1/(1 + exp(alpha_in (r - (R* - dR_in))))``.

    About 0 deep inside the ring, 1/2 at ``R* - dR_in``, ``1 - eps`` at ``R*``, about 1 outside.
    """
    r = np.asarray(r, dtype=float)
    return logistic(_scaled(p.alpha_in, r - (p.r_star - p.dr_in)))


def s_out(r: ArrayLike, p: FormationParams) -> NDArray[np.float64]:
    """Eq 8: ``S_out(r) = 1 - 1/(1 + exp(-alpha_out (r - (R* + dR_out))))``.

    About 1 inside the ring, ``1 - eps`` at ``R*``, 1/2 at ``R* + dR_out``, about 0 outside.
    """
    r = np.asarray(r, dtype=float)
    return logistic(_scaled(p.alpha_out, (p.r_star + p.dr_out) - r))


def n_perp(r: ArrayLike, p: FormationParams) -> NDArray[np.float64]:
    """Eq 9: ``N_perp(r) = exp(-alpha_perp (r - R*)^2)``, ``alpha_perp`` from eq 13 (corrected).

    So ``N_perp(R*) = 1`` and ``N_perp(R* +- (dR_in + dR_out)/2) = eps``.
    """
    r = np.asarray(r, dtype=float)
    alpha = p.alpha_perp
    cap = math.sqrt(_EXP_CAP / alpha)
    t = np.minimum(np.abs(r - p.r_star), cap)
    return np.exp(-alpha * t * t)


def sgn(y_r: ArrayLike, p: FormationParams) -> NDArray[np.float64]:
    """Eq 10: ``SGN(y_r) = 1 - 2/(1 + exp(-alpha_perp y_r))``, a smooth ``-sign(y_r)``.

    Evaluated as the identical ``-tanh(alpha_perp y_r / 2)``, which is exactly odd and never
    overflows. ``y_r`` is the formation-frame y coordinate in metres (eq 3).
    """
    y_r = np.asarray(y_r, dtype=float)
    return -np.tanh(_scaled(0.5 * p.alpha_perp, y_r))


def s_avoid(
    d: ArrayLike,
    p: FormationParams,
    *,
    kappa: float | None = None,
    dr: float | None = None,
) -> NDArray[np.float64]:
    """Eq 14 (corrected): ``S_avoid(d) = kappa / (1 + exp(alpha_avoid (d - dR_avoid)))``.

    ``d`` is the Euclidean distance of eq 13; ``alpha_avoid`` comes from eq 16. Then
    ``S_avoid(0) = kappa - eps``, ``S_avoid(dR_avoid) = kappa/2``, ``S_avoid(2 dR_avoid) = eps``.
    ``kappa`` and ``dr`` override the params' ``kappa`` and ``dr_avoid`` (static obstacles).
    """
    k = p.kappa if kappa is None else float(kappa)
    dr_ = p.dr_avoid if dr is None else float(dr)
    alpha = avoid_slope(k, dr_, p.eps)
    d = np.asarray(d, dtype=float)
    return k * logistic(_scaled(alpha, dr_ - d))
