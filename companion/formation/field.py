"""The formation field and the total field (docs/equations.md, eqs 3, 5, the second "eq 12").

Shapes: ``points`` is ``(N, 2)`` (or a single ``(2,)`` point, which gives ``(2,)`` / scalar
results); ``center`` is ``(2,)`` or ``(N, 2)``; ``heading`` is a scalar or ``(N,)``. Positions
are world-frame ENU metres and ``heading`` is ``phi``, radians counter-clockwise from east.
Returned vectors are world-frame. Results are finite for finite inputs whose coordinates stay
within about 1e300 (so that differences and ``r`` are representable).

One vehicle with a few neighbours (a truck's or a UAV's control step) takes a plain-float path,
:func:`field_at` with the params' :class:`FieldConstants`: the array path's formulas in the same
order, without numpy's per-call overhead; :func:`field_vector` of one point uses it too. The
array path of :func:`formation_vector` is :func:`~companion.formation.batch.formation_rows`:
the step-by-step functions' operations, fused and in chunks (bit-identical to them).

Beyond the paper (docs/equations.md, "Beyond the paper"; every one off by default, so the
functions compute eqs 1-16 as printed unless asked): ``centering`` adds a spring toward the
band's middle where the paper's normal weight is flat (:func:`normal_weight`), and
:func:`field_at` takes a per-neighbour ``margins`` that widens ``dR_avoid`` by each pair's
position uncertainty (:func:`~companion.formation.avoidance.avoid_one`);
:func:`approach_stretch` lengthens the field of a follower far outside the band.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from companion.formation.avoidance import SMALL_NEIGHBORS, avoid_against, avoidance_vector
from companion.formation.batch import formation_rows
from companion.formation.limiting import _EXP_CAP, s_in, s_out
from companion.formation.pair_list import PairList
from companion.formation.params import FormationParams

TANGENTIAL_MODES = ("rear", "front", "cw", "ccw", "none")


@dataclass(frozen=True)
class Obstacles:
    """A group of static obstacles avoided with eq 14's form and their own ``kappa`` and ``dr``.

    ``positions`` is ``(K, 2)`` world metres; ``kappa`` is the peak weight and ``dr`` the distance
    of half weight (contributions beyond ``2 dr`` are dropped, as for neighbours). ``eps`` is the
    formation's. ``field_vector`` also accepts plain ``(positions, kappa, dr)`` tuples.
    """

    positions: NDArray[np.float64]
    kappa: float
    dr: float

    def __post_init__(self) -> None:
        pos = np.asarray(self.positions, dtype=float).reshape(-1, 2)
        if not np.all(np.isfinite(pos)):
            raise ValueError("positions must be finite")
        object.__setattr__(self, "positions", pos)
        for name in ("kappa", "dr"):
            value = float(getattr(self, name))
            if not (np.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and positive, got {value!r}")
            object.__setattr__(self, name, value)


def _points(points: ArrayLike) -> tuple[NDArray[np.float64], bool]:
    p = np.asarray(points, dtype=float)
    if p.shape[-1:] != (2,) or p.ndim > 2:
        raise ValueError(f"points must have shape (N, 2) or (2,), got {p.shape}")
    return p.reshape(-1, 2), p.ndim == 1


def _frame(
    points: NDArray[np.float64], center: ArrayLike, heading: ArrayLike
) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
    """Eq 3: ``(x_r, y_r) = R(-phi)(p - c)``; also returns ``cos(phi)``, ``sin(phi)``."""
    c = np.asarray(center, dtype=float)
    phi = np.asarray(heading, dtype=float)
    cos, sin = np.cos(phi), np.sin(phi)
    dx = points[:, 0] - c[..., 0]
    dy = points[:, 1] - c[..., 1]
    return cos * dx + sin * dy, -sin * dx + cos * dy, cos, sin


def to_formation_frame(points: ArrayLike, center: ArrayLike, heading: ArrayLike) -> NDArray:
    """Eq 3: formation-frame coordinates ``x_r = cos(phi)(x-xc) + sin(phi)(y-yc)``,
    ``y_r = -sin(phi)(x-xc) + cos(phi)(y-yc)``, i.e. ``R(-phi)(p - c)``. Returns ``(N, 2)``."""
    p, single = _points(points)
    xr, yr = _frame(p, center, heading)[:2]
    out = np.stack(np.broadcast_arrays(xr, yr), axis=-1).reshape(-1, 2)
    return out[0] if single else out


def _radius(xr: NDArray[np.float64], yr: NDArray[np.float64], gamma: float) -> NDArray:
    return np.hypot(xr, gamma * yr)


def weighted_radius(
    points: ArrayLike, center: ArrayLike, heading: ArrayLike, params: FormationParams
) -> NDArray[np.float64]:
    """Eq 5: ``r = sqrt(x_r^2 + gamma^2 y_r^2)`` in the formation frame (eq 3). Returns ``(N,)``."""
    p, single = _points(points)
    xr, yr = _frame(p, center, heading)[:2]
    r = np.broadcast_to(_radius(xr, yr, params.gamma), (p.shape[0],))
    return r[0] if single else np.array(r)


def _inward_normal(
    xr: NDArray[np.float64], yr: NDArray[np.float64], gamma: float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """``G+ = -(x_r, gamma^2 y_r)/|(x_r, gamma^2 y_r)|`` (eq 2, direction only), overflow-free.

    At the exact centre the direction is undefined; there ``G+ = (-1, 0)``, so the formation
    vector ``(S_in - S_out) G+`` points outward along the formation's x-axis.
    """
    m = np.maximum(np.abs(xr), np.abs(yr))
    at_centre = m == 0
    scale = np.where(at_centre, 1.0, m)
    ux = np.where(at_centre, 1.0, xr / scale)
    uy = yr / scale
    g2 = gamma * gamma
    if gamma <= 1.0:
        nx, ny = ux, g2 * uy
    else:
        nx, ny = ux / g2, uy
    norm = np.hypot(nx, ny)
    norm = np.where(norm > 0, norm, 1.0)
    return -nx / norm, -ny / norm


def band_middle(params: FormationParams) -> tuple[float, float]:
    """``(r_mid, scale)`` of the centring spring: the band's middle ``R* + (dR_out - dR_in)/2``
    (eq 6, in units of ``r``) and its width scale ``s = w / 4``, ``w = (dR_in + dR_out)/2`` the
    band's half-width (so each edge is ``4 s`` from the middle)."""
    return params.r_star + 0.5 * (params.dr_out - params.dr_in), 0.125 * (params.dr_in
                                                                         + params.dr_out)


def edge_margin(params: FormationParams, margin: float) -> float:
    """How far inside each band edge the centring spring starts (units of ``r``): ``margin``
    (a follower's position uncertainty relative to its leader, m) kept within
    ``[2 s, 3 s]`` (:func:`band_middle`): at least half the half-width for the vehicles' own
    motion (a follower rests where the spring starts, pushed there by its neighbours, and a
    turn, a slow-down or a neighbour's pass moves it by a metre or two from there), and a slack
    middle of at least ``2 s`` (a follower there settles instead of chasing noise)."""
    scale = band_middle(params)[1]
    return min(max(float(margin), 2.0 * scale), 3.0 * scale)


def normal_weight(
    r: ArrayLike, params: FormationParams, centering: float = 0.0, margin: float = 0.0
) -> NDArray[np.float64]:
    """The weight of ``G+`` in the formation vector: ``d = S_in(r) - S_out(r)`` (eqs 7, 8), and
    with ``centering = c > 0`` (beyond the paper) ``clip(d + c spring(r), -1, 1)``,
    ``spring(r) = sign(r - r_mid) tanh(max(m - e, 0) / s)``, ``e`` the distance inside the
    nearer band edge (eq 6), ``m`` :func:`edge_margin` of ``margin`` and ``r_mid``, ``s``
    :func:`band_middle`.

    ``d`` is within ``1e-3`` of 0 over most of the band (docs/equations.md's table), so a
    follower pushed by noise or a neighbour drifts to an edge and sits there, where an error
    in its or its leader's position takes it out, and neighbours crowded at the rear stack
    across the band (nothing resists a radial push). The spring acts within ``m`` of an edge
    (76 % of ``c`` at an edge with ``m = s``), toward the middle; the rest of the band stays
    the paper's. The weight stays in ``[-1, 1]`` and rises monotonically with ``r``; ``c = 0``
    is eq 12 as printed. The spring's stiffness has a price, paid by :func:`way_round`: a
    neighbour can now block the way into the band.
    """
    r = np.asarray(r, dtype=float)
    d = s_in(r, params) - s_out(r, params)
    if not centering:
        return d
    return _centred(r, d, params, centering, margin)


def _centred(r, d, params: FormationParams, centering: float, margin: float) -> NDArray:
    """:func:`normal_weight` from ``d = S_in(r) - S_out(r)``: the spring added and clipped."""
    mid, scale = band_middle(params)
    m = edge_margin(params, margin)
    inside = 4.0 * scale - np.abs(r - mid)
    spring = np.sign(r - mid) * np.tanh(np.maximum(m - inside, 0.0) / scale)
    return np.clip(d + centering * spring, -1.0, 1.0)


def approach_stretch(
    points: ArrayLike, center: ArrayLike, heading: ArrayLike, params: FormationParams,
    gain: float,
) -> NDArray[np.float64]:
    """The factor ``1 + g max(r - (R* + dR_out), 0)`` (beyond the paper; ``g = gain``, 1/m;
    ``r`` eq 5's weighted radius) that a follower's field is multiplied by.

    Outside the band the paper's field has unit magnitude (``S_out`` saturates, eq 8), so a
    truck 120 m away closes at ``speed_gain`` m/s however far it is: 70 s at the E-Maxx's
    1.75, against the 40 s its 3 m/s top speed allows. The stretch grows with the distance
    beyond the band's outer edge and is 1 at the edge and inside it, so the band is entered at
    the paper's speed; the drive's speed limit caps the rest. ``g = 0``: 1 everywhere.
    Returns ``(N,)`` (a scalar for one point).
    """
    r = weighted_radius(points, center, heading, params)
    return 1.0 + gain * np.maximum(r - (params.r_star + params.dr_out), 0.0)


def way_round(
    normal: ArrayLike, an: ArrayLike, yr: ArrayLike, centering: float
) -> NDArray[np.float64]:
    """The weight of ``Gperp`` (the clockwise tangent) of the slide that takes a follower round
    a neighbour blocking its way to the band's middle (beyond the paper, with the centring
    spring of :func:`normal_weight`).

    ``normal`` is the weight of ``G+`` (:func:`normal_weight`), ``an = v_avoid . G+`` the
    avoidance's component along ``G+``, ``yr`` the formation-frame y (eq 3). When ``normal``
    and ``an`` have opposite signs the neighbours push the follower away from where the
    formation pulls it (a truck behind two that hold the rear arc, or two stacked across the
    band): a local minimum of the summed field, in which the stiff spring would hold it
    outside the band for good. The slide is ``c |an| min(|normal|, 1)`` toward the ring's
    front for a follower pulled inward (``sign(yr) Gperp``: on the left half the clockwise
    tangent runs rear to front) and toward its rear for one pulled outward: the rear mode
    gathers followers at the rear, so the room is frontward, a stacked pair parts along the
    ring, and a follower right behind a symmetric pair is at an unstable point, not a trap. It
    is 0 where nothing blocks and for ``c = 0``; the avoidance itself is left whole.
    """
    normal = np.asarray(normal, dtype=float)
    an = np.asarray(an, dtype=float)
    sign = np.sign(normal)
    blocked = np.maximum(-sign * an, 0.0) * np.minimum(np.abs(normal), 1.0)
    side = np.where(np.asarray(yr, dtype=float) >= 0, 1.0, -1.0)
    return centering * blocked * sign * side


def formation_vector(
    points: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    params: FormationParams,
    tangential: str = "rear",
    centering: float = 0.0,
    margin: float = 0.0,
) -> NDArray[np.float64]:
    """The formation field (the paper's second eq 12, as corrected in docs/equations.md):

        v_form = (S_in(r) - S_out(r)) G+ + T * N_perp(r) * Gperp

    with ``r`` from eq 5, ``G+`` the unit inward normal of the ellipse through the point (eq 2),
    ``Gperp = rot(+90 deg) G+`` (a clockwise tangent seen from above), and ``T`` chosen by
    ``tangential``: ``"rear"`` = ``SGN(y_r)`` (eq 10, both halves of the ring drift to the rear),
    ``"front"`` = ``-SGN(y_r)``, ``"cw"`` = +1, ``"ccw"`` = -1, ``"none"`` = 0.
    Computed in the formation frame (eq 3) and rotated back by ``R(phi)``; returns ``(N, 2)``
    world-frame vectors of magnitude at most ``sqrt(2)``. ``centering`` and ``margin`` (beyond
    the paper, 0: off) replace ``S_in - S_out`` by :func:`normal_weight`'s centred weight.
    """
    p, single = _points(points)
    if tangential not in TANGENTIAL_MODES:
        raise ValueError(f"tangential must be one of {TANGENTIAL_MODES}, got {tangential!r}")
    c = np.asarray(center, dtype=float)
    phi = np.asarray(heading, dtype=float)
    normal_fn = None
    if centering:
        normal_fn = functools.partial(_centred, params=params, centering=centering,
                                      margin=margin)
    out = formation_rows(p, c[..., 0], c[..., 1], np.cos(phi), np.sin(phi),
                         field_constants(params), tangential, normal_fn).reshape(-1, 2)
    return out[0] if single else out


ObstacleSpec = Obstacles | tuple[ArrayLike, float, float]


def field_vector(
    points: ArrayLike,
    center: ArrayLike,
    heading: ArrayLike,
    params: FormationParams,
    neighbors: ArrayLike | PairList | None,
    obstacles: Sequence[ObstacleSpec] | None = None,
    tangential: str = "rear",
    centering: float = 0.0,
    margin: float = 0.0,
) -> NDArray[np.float64]:
    """The total field ``v = v_form + v_avoid + v_obstacles`` (docs/equations.md, "Total").

    ``neighbors`` is ``(M, 2)`` positions of the other swarm members (``None`` or empty for none);
    it may include the points themselves, which add nothing (eq 15 at distance 0). A
    :class:`~companion.formation.pair_list.PairList` instead makes the points avoid each other
    through its pairs kept from the last call (a swarm stepped tick after tick; the same
    vectors to rounding). ``obstacles`` is a sequence of :class:`Obstacles` or ``(positions
    (K, 2), kappa, dr)`` tuples, each avoided with eqs 13-16 and its own ``kappa`` and ``dr``.
    ``centering``, ``margin``: see :func:`normal_weight` (beyond the paper; ``centering = 0``:
    eq 12 as printed). Returns
    ``(N, 2)`` (``(2,)`` for one point).
    """
    one = _one_vehicle(points, center, heading, neighbors, obstacles, tangential)
    if one is not None:
        x, y, cx, cy, phi, others = one
        k = field_constants(params)
        return np.array(field_at(x, y, cx, cy, phi, others, k, tangential, centering,
                                 band_margin=margin))
    p, single = _points(points)
    total = formation_vector(p, center, heading, params, tangential, centering, margin)
    if isinstance(neighbors, PairList):
        avoid = neighbors.avoidance(p, params)
    elif neighbors is not None:
        avoid = avoidance_vector(p, neighbors, params)
    if neighbors is not None:
        total += avoid
        if centering:
            xr, yr, cos, sin = _frame(p, center, heading)
            gx, gy = _inward_normal(xr, yr, params.gamma)
            wx, wy = cos * gx - sin * gy, sin * gx + cos * gy  # G+ in the world frame
            normal = normal_weight(_radius(xr, yr, params.gamma), params, centering, margin)
            slide = way_round(normal, avoid[:, 0] * wx + avoid[:, 1] * wy, yr, centering)
            total = total + np.stack(np.broadcast_arrays(-slide * wy, slide * wx), axis=-1)
    for spec in obstacles or ():
        obs = spec if isinstance(spec, Obstacles) else Obstacles(*spec)
        total = total + avoidance_vector(p, obs.positions, params, kappa=obs.kappa, dr=obs.dr)
    return total[0] if single else total


#: the scalar types the one-vehicle fast paths take (plain math instead of numpy)
REAL = (int, float)


def scalar_xy(value: object) -> tuple[float, float] | None:
    """``(x, y)`` floats of one 2-vector (ndarray, list or tuple of reals), else None: the
    test for the one-vehicle fast paths (here and in ``companion.ugv.drive``)."""
    if isinstance(value, np.ndarray):
        if value.shape != (2,):
            return None
        x, y = value.tolist()
    elif isinstance(value, list | tuple) and len(value) == 2:
        x, y = value
    else:
        return None
    if isinstance(x, REAL) and isinstance(y, REAL):
        return float(x), float(y)
    return None


def _one_vehicle(points, center, heading, neighbors, obstacles, tangential):
    """The inputs of one vehicle with a few neighbours as plain floats and lists, or None.

    None sends :func:`field_vector` down the array path (batches, many neighbours, obstacles,
    an unknown ``tangential`` mode, which the array path reports).
    """
    p = scalar_xy(points)
    c = scalar_xy(center)
    if p is None or c is None or not isinstance(heading, REAL) or obstacles:
        return None
    if tangential not in TANGENTIAL_MODES:
        return None
    if neighbors is None:
        others: list = []
    elif isinstance(neighbors, PairList):
        return None
    else:
        nb = np.asarray(neighbors, dtype=float)
        if nb.size > 2 * SMALL_NEIGHBORS or (nb.size and nb.shape[-1] != 2):
            return None
        others = nb.reshape(-1, 2).tolist()
    return p[0], p[1], c[0], c[1], float(heading), others


@dataclass(frozen=True, slots=True)
class FieldConstants:
    """The numbers :func:`field_at` needs from one :class:`FormationParams`, derived once.

    ``inner = R* - dR_in`` and ``outer = R* + dR_out`` (the band edges of eqs 7 and 8),
    ``alpha_in`` / ``alpha_out`` (eqs 11, 12), ``alpha_perp`` (eq 13 corrected) with its
    Gaussian cap ``perp_cap = sqrt(700 / alpha_perp)`` (eq 9), ``half_perp = alpha_perp / 2``
    (eq 10 as ``-tanh``), ``kappa``, ``alpha_avoid`` (eq 16), ``dr_avoid`` and the cutoff
    ``2 dR_avoid`` (eqs 14, 15); each ``lim_*`` is ``700 / slope``, the saturation of
    :func:`~companion.formation.limiting._scaled`; ``r_mid`` / ``mid_scale`` the centring
    spring's middle and width (:func:`band_middle`, beyond the paper) and ``avoid_logit`` the
    numerator ``ln((kappa - eps)/eps)`` of eq 16 (a slope for a widened ``dR_avoid``). The
    values are exactly those the array path computes from the params, so both paths agree to
    rounding.
    """

    r_star: float
    gamma: float
    inner: float
    outer: float
    alpha_in: float
    lim_in: float
    alpha_out: float
    lim_out: float
    alpha_perp: float
    perp_cap: float
    half_perp: float
    lim_sgn: float
    kappa: float
    alpha_avoid: float
    lim_avoid: float
    dr_avoid: float
    cutoff: float
    r_mid: float
    mid_scale: float
    avoid_logit: float

    @classmethod
    def of(cls, params: FormationParams) -> FieldConstants:
        """The constants of ``params`` (eqs 7-16)."""
        alpha_in = params.alpha_in
        alpha_out = params.alpha_out
        alpha_perp = params.alpha_perp
        half_perp = 0.5 * alpha_perp
        alpha_avoid = params.alpha_avoid
        r_mid, mid_scale = band_middle(params)
        return cls(
            r_star=params.r_star,
            gamma=params.gamma,
            inner=params.r_star - params.dr_in,
            outer=params.r_star + params.dr_out,
            alpha_in=alpha_in,
            lim_in=_EXP_CAP / alpha_in,
            alpha_out=alpha_out,
            lim_out=_EXP_CAP / alpha_out,
            alpha_perp=alpha_perp,
            perp_cap=math.sqrt(_EXP_CAP / alpha_perp),
            half_perp=half_perp,
            lim_sgn=_EXP_CAP / half_perp,
            kappa=params.kappa,
            alpha_avoid=alpha_avoid,
            lim_avoid=_EXP_CAP / alpha_avoid,
            dr_avoid=params.dr_avoid,
            cutoff=2.0 * params.dr_avoid,
            r_mid=r_mid,
            mid_scale=mid_scale,
            avoid_logit=math.log(params.kappa - params.eps) - math.log(params.eps),
        )


@functools.lru_cache(maxsize=64)
def field_constants(params: FormationParams) -> FieldConstants:
    """:meth:`FieldConstants.of`, remembered for the last 64 distinct params (a fleet uses a
    handful; FormationParams is frozen, so equal params share their constants)."""
    return FieldConstants.of(params)


def field_at(
    x: float,
    y: float,
    cx: float,
    cy: float,
    phi: float,
    others: Iterable[Sequence[float]],
    k: FieldConstants,
    tangential: str = "rear",
    centering: float = 0.0,
    margins: Sequence[float] | None = None,
    band_margin: float = 0.0,
    tangential_yield: float = 0.0,
) -> tuple[float, float]:
    """The total field ``v = v_form + v_avoid`` (docs/equations.md, "Total") at one point, in
    plain floats: what :func:`field_vector` computes for one vehicle, formula for formula.

    ``(x, y)`` the point and ``(cx, cy)`` the centre (world ENU metres), ``phi`` the heading
    (rad CCW from east), ``others`` the neighbours' ``(x, y)`` (eqs 13-16; the point itself adds
    nothing), ``k`` the params' :class:`FieldConstants` (:func:`field_constants`), ``tangential``
    one of :data:`TANGENTIAL_MODES` (not checked here). Steps: eq 3, eq 5, the inward normal of
    eq 2 (overflow-free, ``(-1, 0)`` at the exact centre, see :func:`_inward_normal`), eqs 7-10
    (every exponent saturated as in :mod:`companion.formation.limiting`), the second eq 12, then
    eqs 14-15 for every neighbour closer than ``2 dR_avoid``. Returns ``(vx, vy)``.

    Beyond the paper (off by default): ``centering`` the spring of :func:`normal_weight` (its
    ``margin`` is ``band_margin``) and the slide of :func:`way_round`; ``margins`` one length
    (m) per neighbour added to ``dR_avoid`` for that pair
    (:func:`~companion.formation.avoidance.avoid_one`).
    """
    cos, sin = math.cos(phi), math.sin(phi)
    dx, dy = x - cx, y - cy
    xr = cos * dx + sin * dy
    yr = -sin * dx + cos * dy
    gamma = k.gamma
    r = math.hypot(xr, gamma * yr)
    # inward normal G+ (eq 2, direction only)
    m = max(abs(xr), abs(yr))
    if m == 0:
        ux, uy = 1.0, 0.0
    else:
        ux, uy = xr / m, yr / m
    g2 = gamma * gamma
    nx, ny = (ux, g2 * uy) if gamma <= 1.0 else (ux / g2, uy)
    norm = math.hypot(nx, ny)
    if not norm > 0:
        norm = 1.0
    gx, gy = -nx / norm, -ny / norm
    # S_in (eq 7) and S_out (eq 8): saturated logistics through exp(-|z|)
    lim = k.lim_in
    z = k.alpha_in * min(max(r - k.inner, -lim), lim)
    e = math.exp(-abs(z))
    s_in_ = 1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e)
    lim = k.lim_out
    z = k.alpha_out * min(max(k.outer - r, -lim), lim)
    e = math.exp(-abs(z))
    s_out_ = 1.0 / (1.0 + e) if z >= 0 else e / (1.0 + e)
    normal = s_in_ - s_out_
    if centering:
        scale = k.mid_scale
        m = min(max(band_margin, 2.0 * scale), 3.0 * scale)
        off = r - k.r_mid
        spring = math.tanh(max(m - (4.0 * scale - abs(off)), 0.0) / scale)
        normal += centering * (spring if off >= 0 else -spring)
        normal = min(max(normal, -1.0), 1.0)
    if tangential == "none":
        tang = 0.0
    else:
        # N_perp (eq 9), its distance capped before squaring
        t = min(abs(r - k.r_star), k.perp_cap)
        n_perp_ = math.exp(-k.alpha_perp * t * t)
        if tangential == "cw":
            factor = 1.0
        elif tangential == "ccw":
            factor = -1.0
        else:
            # SGN (eq 10) as -tanh(alpha_perp y_r / 2)
            lim = k.lim_sgn
            factor = -math.tanh(k.half_perp * min(max(yr, -lim), lim))
            if tangential == "front":
                factor = -factor
        tang = factor * n_perp_
    # avoidance (eqs 14, 15 summed), and with the yield the push against the tangential drift
    toward = (0.0, 0.0)
    if tangential_yield and tang:
        side = 1.0 if tang > 0 else -1.0
        toward = (-side * (cos * gy + sin * gx), side * (cos * gx - sin * gy))
    if margins is None:
        ax, ay, against = avoid_against(x, y, others, k.kappa, k.alpha_avoid, k.dr_avoid,
                                        toward=toward)
    else:
        ax, ay, against = avoid_against(x, y, others, k.kappa, k.alpha_avoid, k.dr_avoid,
                                        margins, k.avoid_logit, toward)
    if against:
        tang *= max(0.0, 1.0 - tangential_yield * against)
    fx = normal * gx - tang * gy
    fy = normal * gy + tang * gx
    vx = cos * fx - sin * fy
    vy = sin * fx + cos * fy
    if centering and (ax or ay):
        # the slide round a blocking neighbour (way_round); G+ and Gperp in the world frame
        wx, wy = cos * gx - sin * gy, sin * gx + cos * gy
        an = ax * wx + ay * wy
        sign = 1.0 if normal > 0 else -1.0 if normal < 0 else 0.0
        blocked = max(-sign * an, 0.0) * min(abs(normal), 1.0)
        slide = centering * blocked * (sign if yr >= 0 else -sign)
        ax, ay = ax - slide * wy, ay + slide * wx
    return vx + ax, vy + ay
