"""Formation parameters and the slopes derived from them (docs/equations.md, eqs 11-13, 16).

Every length is in metres of the weighted radius ``r`` of eq 5 (along the formation's x-axis that
is plain metres; along its y-axis one unit of ``r`` is ``1/gamma`` metres), except ``dr_avoid``,
which is a plain Euclidean distance (eq 13).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any

_TABLE1: dict[str, float] = {
    "r_star": 7.0,
    "gamma": 0.5,
    "kappa": 1.0,
    "dr_in": 3.0,
    "dr_out": 4.0,
    "dr_avoid": 5.0,
    "eps": 1e-4,
}


def avoid_slope(kappa: float, dr: float, eps: float) -> float:
    """``alpha_avoid = ln((kappa - eps)/eps) / dR`` (eq 16), for ``kappa > eps`` and ``dR > 0``.

    Raises ``ValueError`` naming ``kappa`` or ``dr`` when they are out of range, so obstacle
    overrides (eq 14 with their own ``kappa`` and ``dR``) are checked like the params themselves.
    """
    if not math.isfinite(kappa) or not kappa > eps:
        raise ValueError(f"kappa must be finite and greater than eps={eps!r}, got {kappa!r}")
    if not math.isfinite(dr) or not dr > 0:
        raise ValueError(f"dr must be finite and positive, got {dr!r}")
    alpha = (math.log(kappa - eps) - math.log(eps)) / dr
    if not (math.isfinite(alpha) and alpha > 0):
        raise ValueError(f"dr={dr!r} with kappa={kappa!r} gives an unusable slope {alpha!r}")
    return alpha


@dataclass(frozen=True, slots=True)
class FormationParams:
    """The seven control variables of the formation field (Table 1 of the paper).

    ``r_star``: the ring ``r = R*`` (eq 4), semi-axis along the formation's x-axis.
    ``gamma``: axis ratio; the ring's semi-axis along y is ``r_star / gamma`` (eq 5).
    ``kappa``: peak weight of the avoidance sigmoid (eq 14).
    ``dr_in``, ``dr_out``: inner and outer half-widths of the band (eq 6).
    ``dr_avoid``: the distance at which the avoidance weight is ``kappa/2`` (eq 14 corrected).
    ``eps``: the small value the limiting functions take at their reference points (eqs 11-16).

    Construction validates every field (``ValueError`` naming it): all finite, ``r_star``,
    ``gamma`` and the widths positive, ``0 < eps < 0.5`` and ``eps < kappa``.
    """

    r_star: float
    gamma: float
    kappa: float
    dr_in: float
    dr_out: float
    dr_avoid: float
    eps: float

    def __post_init__(self) -> None:
        for name in _FIELD_NAMES:
            raw = getattr(self, name)
            value = raw
            if type(raw) is not float:
                if isinstance(raw, str | bytes | bool):
                    raise ValueError(f"{name} must be a real number, got {raw!r}")
                try:
                    value = float(raw)
                except (TypeError, ValueError):
                    raise ValueError(f"{name} must be a real number, got {raw!r}") from None
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {raw!r}")
            if value is not raw:
                object.__setattr__(self, name, value)
        for name in ("r_star", "gamma", "dr_in", "dr_out", "dr_avoid"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)!r}")
        if not 0 < self.eps < 0.5:
            raise ValueError(f"eps must satisfy 0 < eps < 0.5, got {self.eps!r}")
        if not self.kappa > self.eps:
            raise ValueError(f"kappa must be greater than eps={self.eps!r}, got {self.kappa!r}")
        for name, alpha in (
            ("dr_in", self.alpha_in),
            ("dr_out", self.alpha_out),
            ("dr_in/dr_out", self.alpha_perp),
            ("dr_avoid", self.alpha_avoid),
        ):
            if not (math.isfinite(alpha) and alpha > 0):
                raise ValueError(f"{name} out of range: its slope would be {alpha!r}")

    @classmethod
    def table1(cls) -> FormationParams:
        """Table 1 of the paper: ``R*=7, gamma=0.5, kappa=1, dR_in=3, dR_out=4, dR_avoid=5,
        eps=1e-4`` (a 7 m x 14 m ring)."""
        return cls(**_TABLE1)

    @classmethod
    def from_axes(cls, a: float, b: float, **others: Any) -> FormationParams:
        """The params whose ring has semi-axis ``a`` along x and ``b`` along y (eq 5):
        ``R* = a``, ``gamma = a/b``. Fields not given in ``others`` take their Table 1 values."""
        unknown = set(others) - (set(_TABLE1) - {"r_star", "gamma"})
        if unknown:
            raise ValueError(f"from_axes got unexpected field(s): {', '.join(sorted(unknown))}")
        a = float(a)
        b = float(b)
        if not (math.isfinite(a) and a > 0):
            raise ValueError(f"a (r_star) must be finite and positive, got {a!r}")
        if not (math.isfinite(b) and b > 0):
            raise ValueError(f"b must be finite and positive, got {b!r}")
        fields = {k: v for k, v in _TABLE1.items() if k not in ("r_star", "gamma")}
        fields.update(others)
        return cls(r_star=a, gamma=a / b, **fields)

    @classmethod
    def of(cls, source: Any, reuse: FormationParams | None = None) -> FormationParams:
        """The params carried by any object with the seven field names (a config section, a
        received FORMATION broadcast), validated here; ``reuse`` itself when ``source``
        carries its values as floats (every field of a valid params is non-zero and finite, so
        equal floats are the same: a leader's repeated broadcasts are not validated again)."""
        if reuse is not None:
            for name in _FIELD_NAMES:
                value = getattr(source, name)
                if type(value) is not float or value != getattr(reuse, name):
                    break
            else:
                return reuse
        return cls(**{name: getattr(source, name) for name in _TABLE1})

    def replace(self, **changes: Any) -> FormationParams:
        """A copy with some fields changed (validated again)."""
        return dataclasses.replace(self, **changes)

    def with_ring(self, r_star: float, gamma: float) -> FormationParams:
        """A copy with another ring (eqs 4, 5): ``replace(r_star=..., gamma=...)`` for a hot path.

        Only ``r_star`` and ``gamma`` are checked (finite floats, positive); the other fields were
        validated when ``self`` was made, and none of the slopes (eqs 11-13, 16) depends on the
        ring, so they stay valid. ``ValueError`` names the offending field.
        """
        r_star = float(r_star)
        gamma = float(gamma)
        for name, value in (("r_star", r_star), ("gamma", gamma)):
            if not (math.isfinite(value) and value > 0):
                raise ValueError(f"{name} must be finite and positive, got {value!r}")
        new = object.__new__(FormationParams)
        for name in _FIELD_NAMES:
            object.__setattr__(new, name, getattr(self, name))
        object.__setattr__(new, "r_star", r_star)
        object.__setattr__(new, "gamma", gamma)
        return new

    @property
    def semi_axes(self) -> tuple[float, float]:
        """The ring's semi-axes in metres, ``(R*, R*/gamma)`` along the formation's x and y."""
        return self.r_star, self.r_star / self.gamma

    @property
    def logit(self) -> float:
        """``L = ln((1 - eps)/eps)``, shared by eqs 11 and 12."""
        return math.log((1.0 - self.eps) / self.eps)

    @property
    def alpha_in(self) -> float:
        """``alpha_in = L / dR_in`` (eq 11), so that ``S_in(R*) = 1 - eps``."""
        return self.logit / self.dr_in

    @property
    def alpha_out(self) -> float:
        """``alpha_out = L / dR_out`` (eq 12), so that ``S_out(R*) = 1 - eps``."""
        return self.logit / self.dr_out

    @property
    def band_half_width(self) -> float:
        """``w = (dR_in + dR_out)/2``, the half-width used by eq 13 (corrected)."""
        return 0.5 * (self.dr_in + self.dr_out)

    @property
    def alpha_perp(self) -> float:
        """``alpha_perp = ln(1/eps) / w^2`` (eq 13 corrected), so that ``N_perp(R* +- w) = eps``."""
        w = self.band_half_width
        return math.log(1.0 / self.eps) / (w * w)

    @property
    def alpha_avoid(self) -> float:
        """``alpha_avoid = ln((kappa - eps)/eps) / dR_avoid`` (eq 16)."""
        return avoid_slope(self.kappa, self.dr_avoid, self.eps)


#: the field names in declaration order (validated by ``__post_init__`` without re-listing them)
_FIELD_NAMES = tuple(f.name for f in dataclasses.fields(FormationParams))


@dataclass(frozen=True, slots=True)
class BeyondPaper:
    """What a follower adds to the paper's field (docs/equations.md, "Beyond the paper").

    Every default is the paper's pure form (eqs 1-16 alone, the mechanism off); the robust
    values a fleet flies with are ``companion.config``'s defaults (``formation.beyond_paper``).

    ``centering``: gain ``c`` in ``[0, 1]`` of the spring that keeps a follower off the band's
    edges, where the paper's normal weight is flat (:func:`companion.formation.field.
    normal_weight`; how far off: its position uncertainty relative to the leader's,
    :func:`pair_margin` with the accuracy settings below).
    ``accuracy_sigmas``: ``z >= 0``; each avoided pair's ``dR_avoid`` is widened by ``z`` times
    the pair's relative position uncertainty from the accuracies both report
    (:func:`pair_margin`). ``accuracy_correlation``: ``rho`` in ``[0, 1]``, the correlation of
    two receivers' errors in one field (atmosphere, ephemeris and clock are common to them).
    ``heading_rate``: rad/s, the fastest turn of the heading a follower steers by, and with it
    the hold of the last broadcast heading while FORMATION is stale
    (:class:`companion.formation.heading.HeadingHold`; None: the paper-era fallback, the
    leader's track or yaw at once). ``heading_hold_s``: how long a stale broadcast heading is
    held before the follower turns (at ``heading_rate``) to the leader's track or yaw.
    ``approach_gain``: ``g >= 0`` (1/m); outside the band the field is stretched by
    ``1 + g d``, ``d`` the follower's distance beyond the band's outer edge in units of eq 5's
    ``r`` (:func:`approach_stretch`), so a far follower closes at its top speed instead of at
    the sigmoid's unit magnitude.
    ``turn_feed_forward``: the follower's feed-forward carries the ring's turn as well as its
    centre's velocity: ``omega x (p - c)`` with ``omega`` the rate of the heading it steers by,
    the velocity of its own place on the ring, so a turning ring does not leave it behind to be
    pulled back by the band's edge.
    ``tangential_yield``: ``y >= 0``; a follower's tangential drift (eq 12's ``T N_perp``) is
    scaled by ``max(0, 1 - y a)``, ``a`` the push of the neighbours ahead of it against that
    drift (:func:`companion.formation.avoidance.avoid_against`), so a queue at the rear of the
    ring does not press its head into the next truck, nor its middle out of the band.
    """

    centering: float = 0.0
    accuracy_sigmas: float = 0.0
    accuracy_correlation: float = 0.0
    heading_rate: float | None = None
    heading_hold_s: float = 0.0
    approach_gain: float = 0.0
    turn_feed_forward: bool = False
    tangential_yield: float = 0.0

    def __post_init__(self) -> None:
        for name in ("centering", "accuracy_correlation"):
            value = getattr(self, name)
            if not (math.isfinite(value) and 0.0 <= value <= 1.0):
                raise ValueError(f"{name} must be in [0, 1], got {value!r}")
        for name in ("accuracy_sigmas", "heading_hold_s", "approach_gain", "tangential_yield"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be finite and >= 0, got {value!r}")
        rate = self.heading_rate
        if rate is not None and not (math.isfinite(rate) and rate > 0.0):
            raise ValueError(f"heading_rate must be > 0 (or None), got {rate!r}")

    @property
    def pure(self) -> bool:
        """Every mechanism off: the paper's field as printed."""
        return self == PAPER


#: the paper's pure form: no mechanism beyond eqs 1-16
PAPER = BeyondPaper()


def pair_margin(h_own: float, h_peer: float, sigmas: float, correlation: float) -> float:
    """How much wider ``dR_avoid`` is kept for one pair (m): ``z * sqrt(s1^2 + s2^2 - 2 rho s1
    s2)``, the standard deviation of the difference of two position errors of standard
    deviations ``s1 = h_own`` and ``s2 = h_peer`` (m, each receiver's reported 1-sigma
    horizontal accuracy, GPS_RAW_INT ``h_acc``) with correlation ``rho``, times ``z = sigmas``.

    Two receivers of one class in one field share most of their error (the single-frequency
    budget puts about 97 % of its variance in the atmosphere, clock and ephemeris; National
    Research Council, *The Global Positioning System*, 1995, Table C-1), so their difference is
    far smaller than either; a corrected receiver (RTK) next to an uncorrected one shares none
    of it, and the difference is the uncorrected one's whole error, which ``rho s1 s2`` (small
    with ``s1`` small) lets through. An unknown accuracy (NaN, or not positive) counts as 0.
    """
    s1 = h_own if h_own > 0 else 0.0
    s2 = h_peer if h_peer > 0 else 0.0
    var = s1 * s1 + s2 * s2 - 2.0 * correlation * s1 * s2
    return sigmas * math.sqrt(var) if var > 0 else 0.0
