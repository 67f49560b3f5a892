"""``kind: formation``: the parameters of the elliptical formation field (Table 1).

See ``docs/equations.md``. The same model is used inline (a UGV's or alpha's ``formation:``
section) and as a file of its own, referenced as ``formation: {file: ../formation/table1.yaml}``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Annotated, Literal

from pydantic import Field, model_validator

from companion.config.api import register_kind
from companion.config.types import ConfigModel, PositiveFloat, include, problems_from

if TYPE_CHECKING:
    from companion.formation import FormationParams

#: How the tangential part of the formation vector is formed (``equations.md``).
Tangential = Literal["rear", "front", "cw", "ccw", "none"]


class FormationConfig(ConfigModel):
    """Formation field parameters (metres), plus the tangential mode.

    ``r_star`` semi-axis along the heading; ``gamma`` = a/b axis ratio; ``kappa`` avoidance gain;
    ``dr_in`` / ``dr_out`` band widths inside / outside ``r_star``; ``dr_avoid`` the avoidance
    distance; ``eps`` the limiting functions' tolerance (``0 < eps < 0.5`` and ``eps < kappa``).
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
