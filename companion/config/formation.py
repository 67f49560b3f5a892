"""``kind: formation``: the parameters of the elliptical formation field (Table 1).

See ``docs/equations.md``. The same model is used inline (a UGV's or alpha's ``formation:``
section) and as a file of its own, referenced as ``formation: {file: ../formation/table1.yaml}``.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Annotated, Any, Literal

from pydantic import Field, model_validator

from companion.config.api import register_kind
from companion.config.types import (
    ConfigModel,
    NonNegativeFloat,
    PositiveFloat,
    include,
    problems_from,
)

if TYPE_CHECKING:
    from companion.formation import BeyondPaper, FormationParams

#: How the tangential part of the formation vector is formed (``equations.md``).
Tangential = Literal["rear", "front", "cw", "ccw", "none"]


#: ``beyond_paper: paper``: every mechanism off, the paper's field (eqs 1-16) alone
PAPER_FORM: dict[str, Any] = {
    "centering_gain": 0.0,
    "accuracy_sigmas": 0.0,
    "accuracy_correlation": 0.0,
    "heading_rate_deg_s": None,
    "heading_hold_s": 0.0,
    "approach_gain_per_m": 0.0,
    "turn_feed_forward": False,
    "tangential_yield": 0.0,
}


class BeyondPaperConfig(ConfigModel):
    """``beyond_paper:``: what a follower adds to the paper's field (docs/equations.md, "Beyond
    the paper"); the defaults are the robust form, ``beyond_paper: paper`` the paper's alone.

    ``centering_gain`` (0..1, 0: off): a spring that keeps a follower off the band's edges
    (by its position uncertainty relative to its leader's) where the paper's normal weight is
    flat. ``accuracy_sigmas`` (0: off) and ``accuracy_correlation`` (0..1):
    each avoided pair's ``dr_avoid`` is widened by ``accuracy_sigmas`` standard deviations of
    the difference of the two positions' errors, from the accuracies both GPS receivers report
    (GPS_RAW_INT ``h_acc``) and the correlation of two receivers' errors in one field.
    ``heading_rate_deg_s`` (null: off): the fastest turn of the heading a follower steers by;
    with it, a stale FORMATION's last heading (and ring) is held ``heading_hold_s`` before the
    follower turns to the leader's track or yaw. ``approach_gain_per_m`` (0: off): outside the
    band a follower's field is stretched by ``1 + g d``, ``d`` its distance beyond the band's
    outer edge (m), so a far follower closes at its top speed. ``turn_feed_forward`` (false:
    off, the default: measured no net gain, docs/equations.md): the follower's feed-forward
    adds the velocity of its own place on the turning ring. ``tangential_yield`` (0: off): the
    tangential drift is scaled by ``max(0, 1 - y a)``, ``a`` the neighbours' push against it from
    ahead, so a queue at the ring's rear does not press into itself or stack across the band.
    """

    centering_gain: Annotated[float, Field(ge=0, le=1)] = 1.0
    accuracy_sigmas: NonNegativeFloat = 2.0
    accuracy_correlation: Annotated[float, Field(ge=0, le=1)] = 0.95
    heading_rate_deg_s: PositiveFloat | None = 10.0
    heading_hold_s: NonNegativeFloat = 10.0
    approach_gain_per_m: NonNegativeFloat = 0.25
    turn_feed_forward: bool = False
    tangential_yield: NonNegativeFloat = 1.0

    @model_validator(mode="before")
    @classmethod
    def _paper(cls, value: Any) -> Any:
        if isinstance(value, str):
            if value != "paper":
                raise ValueError(f"must be 'paper' or a mapping of its fields (got {value!r})")
            return dict(PAPER_FORM)
        return value

    def to_params(self) -> BeyondPaper:
        """The :class:`companion.formation.BeyondPaper` of this section."""
        from companion.formation import BeyondPaper

        rate = self.heading_rate_deg_s
        return BeyondPaper(
            centering=self.centering_gain,
            accuracy_sigmas=self.accuracy_sigmas,
            accuracy_correlation=self.accuracy_correlation,
            heading_rate=None if rate is None else math.radians(rate),
            heading_hold_s=self.heading_hold_s,
            approach_gain=self.approach_gain_per_m,
            turn_feed_forward=self.turn_feed_forward,
            tangential_yield=self.tangential_yield,
        )


class FormationConfig(ConfigModel):
    """Formation field parameters (metres), plus the tangential mode.

    ``r_star`` semi-axis along the heading; ``gamma`` = a/b axis ratio; ``kappa`` avoidance gain;
    ``dr_in`` / ``dr_out`` band widths inside / outside ``r_star``; ``dr_avoid`` the avoidance
    distance; ``eps`` the limiting functions' tolerance (``0 < eps < 0.5`` and ``eps < kappa``).
    ``beyond_paper``: what a follower adds to the paper's field (:class:`BeyondPaperConfig`);
    a leader broadcasts the seven parameters only.
    """

    kind: Literal["formation"] = "formation"
    r_star: PositiveFloat
    gamma: PositiveFloat
    kappa: PositiveFloat
    dr_in: PositiveFloat
    dr_out: PositiveFloat
    dr_avoid: PositiveFloat
    eps: Annotated[float, Field(gt=0, lt=0.5)]
    tangential: Tangential = "rear"
    beyond_paper: BeyondPaperConfig = BeyondPaperConfig()

    @model_validator(mode="after")
    def _check_eps(self) -> FormationConfig:
        if not self.eps < self.kappa:
            problems_from([(("eps",), f"must be < kappa ({self.kappa:g}) (got {self.eps:g})")])
        return self

    def to_params(self) -> FormationParams:
        """Build the :class:`companion.formation.FormationParams` for the field code."""
        from companion.formation import FormationParams

        return FormationParams.of(self)


#: A field holding a formation inline or as ``{file: path}`` relative to the referencing file.
FormationRef = include(FormationConfig)

register_kind("formation", FormationConfig)
