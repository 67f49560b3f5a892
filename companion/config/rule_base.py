"""``kind: rule_base``: the fuzzy controllers' rule bases, ``configs/fuzzy/*.yaml``.

The paper's controllers (section 3) are tables of constant consequents over complete rule grids;
a tuned table is data, so it lives in YAML, one file per airframe::

    kind: rule_base                  # required, exactly this
    airframe: maxi-joker             # free text
    controllers:
      roll_pitch:                    # one entry per controller
        output: text describing the output and its sign
        inputs:                      # in consequent axis order
          - name: position_error
            unit: m
            range: [-10.0, 10.0]
            sets: 5                  # n uniform triangular sets with shoulder ends, or a list:
                                     # - {shape: triangular, points: [a, b, c], label: NB}
                                     #   (a or c null = shoulder)
                                     # - {shape: gaussian, mean: 0.0, sigma: 1.0, label: Z}
        consequents: [[...]]         # nested lists, shape (n1, n2, ...)
        integral:                    # optional: position-error integrator of the hover
          k_per_s: 0.1               #   controller (companion.uav.hover), numbers >= 0
          zone_m: 2.0
          limit_m: 3.0
          still_mps: 0.3

:class:`RuleBaseConfig` validates a file like every other config (``file:line: field: problem``,
``companion check``) and builds the engine's objects (:class:`companion.fuzzy.SugenoFIS`), which
take plain numbers and read no file (:func:`load_hover_controller`: the UAV's four controllers
from one file). :func:`dump_rule_bases` writes the same form back (the builder's output,
``companion fuzzy build``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
import yaml
from pydantic import (
    BeforeValidator,
    Field,
    PrivateAttr,
    TypeAdapter,
    ValidationError,
    model_validator,
)

from companion.config.api import field_problems, load_as, register_kind, validate_document
from companion.config.errors import ConfigError, ConfigErrors
from companion.config.loader import Document, plain
from companion.config.problems import FieldProblems
from companion.config.types import ConfigModel, NonNegativeFloat
from companion.fuzzy.engine import Gaussian, InputVariable, SugenoFIS, Triangular
from companion.uav.hover import HoverController, IntegralGains

__all__ = [
    "INTEGRAL_KEYS",
    "RuleBaseConfig",
    "RuleBaseError",
    "dump_rule_bases",
    "load_hover_controller",
    "load_integral",
    "load_rule_base",
    "load_rule_bases",
    "parse_rule_bases",
]

#: keys of a controller's optional ``integral`` section
INTEGRAL_KEYS = ("k_per_s", "zone_m", "limit_m", "still_mps")


class RuleBaseError(ConfigErrors):
    """Every problem of a rule-base file, or a controller it does not hold: ``companion.config``'s
    :class:`~companion.config.errors.ConfigErrors` (``file``, ``line``, ``field`` and ``message``
    are the first problem's)."""


def _range(value: Any) -> Any:
    """Refuse a range of other than two numbers as one error at ``range``."""
    if isinstance(value, tuple | list) and len(value) != 2:
        raise ValueError(f"must be [lo, hi] (got {len(value)} items)")
    return value


class SetConfig(ConfigModel):
    """One membership set: ``triangular`` with ``points: [a, b, c]`` (``a`` or ``c`` null: a
    shoulder) or ``gaussian`` with ``mean`` and ``sigma``."""

    shape: Literal["triangular", "gaussian"]
    label: str = ""
    points: tuple[float | None, float, float | None] | None = None
    mean: float | None = None
    sigma: float | None = None

    @model_validator(mode="after")
    def _shape_fields(self) -> SetConfig:
        wanted = ("points",) if self.shape == "triangular" else ("mean", "sigma")
        missing = [((name,), f"required for a {self.shape} set") for name in wanted
                   if getattr(self, name) is None]
        others = [((name,), f"not a field of a {self.shape} set")
                  for name in ("points", "mean", "sigma")
                  if name not in wanted and getattr(self, name) is not None]
        if missing or others:
            raise FieldProblems(*missing, *others)
        try:
            self.to_set()
        except ValueError as exc:
            raise FieldProblems(((wanted[0],), str(exc))) from None
        return self

    def to_set(self) -> Triangular | Gaussian:
        """The engine's set."""
        if self.shape == "gaussian":
            assert self.mean is not None and self.sigma is not None
            return Gaussian(self.mean, self.sigma, self.label)
        assert self.points is not None
        a, b, c = self.points
        return Triangular(-math.inf if a is None else a, b, math.inf if c is None else c,
                          self.label)


_SETS = TypeAdapter(tuple[SetConfig, ...])


def _count_or_sets(value: Any) -> Any:
    """``sets``: a count of uniform sets (an int) or a list of sets, validated as the one it is."""
    if isinstance(value, int) and not isinstance(value, bool):
        return value
    if isinstance(value, tuple):
        try:
            return _SETS.validate_python(value)
        except ValidationError as exc:
            raise field_problems(exc, tuple[SetConfig, ...]) from None
    raise ValueError(f"must be a count or a list of sets (got {value!r})")


class InputConfig(ConfigModel):
    """One input of a controller: its name, unit, range ``[lo, hi]`` (inputs are clipped to it)
    and its sets (a count of uniform triangular sets with shoulder ends, or a list)."""

    name: Annotated[str, Field(min_length=1)]
    unit: str = ""
    range: Annotated[tuple[float, float], BeforeValidator(_range)]
    sets: Annotated[int | tuple[SetConfig, ...], BeforeValidator(_count_or_sets)]

    @model_validator(mode="after")
    def _variable(self) -> InputConfig:
        try:
            self.to_variable()
        except ValueError as exc:
            raise FieldProblems(((), str(exc))) from None
        return self

    def to_variable(self) -> InputVariable:
        """The engine's input variable."""
        lo, hi = self.range
        if isinstance(self.sets, int):
            return InputVariable.uniform(self.name, lo, hi, self.sets, self.unit)
        return InputVariable(self.name, lo, hi, tuple(s.to_set() for s in self.sets), self.unit)


class IntegralConfig(ConfigModel):
    """``integral:``: the position-error integrator of a hover controller's axis group
    (:class:`companion.uav.hover.IntegralGains`; a key left out keeps its default there)."""

    k_per_s: NonNegativeFloat | None = None
    zone_m: NonNegativeFloat | None = None
    limit_m: NonNegativeFloat | None = None
    still_mps: NonNegativeFloat | None = None

    def gains(self) -> dict[str, float]:
        """The numbers given, by key."""
        return {key: value for key in INTEGRAL_KEYS if (value := getattr(self, key)) is not None}


class ControllerConfig(ConfigModel):
    """One controller: its inputs in consequent axis order and the consequents, nested lists of
    numbers of shape ``(n1, n2, ...)``, one per rule."""

    output: str = ""
    inputs: Annotated[tuple[InputConfig, ...], Field(min_length=1)]
    consequents: Any
    integral: IntegralConfig | None = None
    _fis: SugenoFIS | None = PrivateAttr(default=None)

    def build(self, name: str) -> SugenoFIS:
        """The engine's controller, named ``name``."""
        try:
            table = np.array(self.consequents, dtype=float)
        except (TypeError, ValueError):
            raise FieldProblems((("consequents",), "must be nested lists of numbers")) from None
        try:
            return SugenoFIS([i.to_variable() for i in self.inputs], table, name=name)
        except ValueError as exc:
            raise FieldProblems((("consequents",), str(exc))) from None


class RuleBaseConfig(ConfigModel):
    """A ``kind: rule_base`` file: the controllers of one airframe, by name."""

    kind: Literal["rule_base"] = "rule_base"
    airframe: str = ""
    controllers: Annotated[dict[str, ControllerConfig], Field(min_length=1)]

    @model_validator(mode="after")
    def _tables(self) -> RuleBaseConfig:
        problems = []
        for name, controller in self.controllers.items():
            try:
                controller._fis = controller.build(name)
            except FieldProblems as exc:
                problems += [(("controllers", name, *loc), message)
                             for loc, message in exc.problems]
        if problems:
            raise FieldProblems(*problems)
        return self

    def to_params(self) -> dict[str, SugenoFIS]:
        """Every controller as the engine's :class:`~companion.fuzzy.SugenoFIS`, by name."""
        out = {}
        for name, controller in self.controllers.items():
            fis = controller._fis
            out[name] = controller.build(name) if fis is None else fis
        return out


def _load(path: str | os.PathLike[str]) -> RuleBaseConfig:
    try:
        return load_as(path, RuleBaseConfig)
    except ConfigErrors as exc:
        raise RuleBaseError(exc.errors) from None


def parse_rule_bases(doc: Mapping[str, Any], file: str = "<rule_base>") -> dict[str, SugenoFIS]:
    """Every controller of a rule-base document already parsed (a mapping, lists as lists),
    by name; ``file`` names it in errors, which carry no line."""
    document = Document(Path(file), plain(doc), {})
    try:
        return validate_document(document, RuleBaseConfig).to_params()
    except ConfigErrors as exc:
        raise RuleBaseError(ConfigError(e.file, None, e.field, e.message)
                            for e in exc.errors) from None


def load_rule_bases(path: str | os.PathLike[str]) -> dict[str, SugenoFIS]:
    """Every controller in a rule-base file, by name."""
    return _load(path).to_params()


def _controller(config: RuleBaseConfig, path: str | os.PathLike[str],
                controller: str) -> ControllerConfig:
    if controller not in config.controllers:
        have = sorted(config.controllers)
        raise RuleBaseError([ConfigError(path, None, f"controllers.{controller}",
                                         f"no such controller (have {have})")])
    return config.controllers[controller]


def load_integral(path: str | os.PathLike[str], controller: str) -> dict[str, float] | None:
    """The ``integral`` section of one controller (``None`` when it has none)."""
    integral = _controller(_load(path), path, controller).integral
    return None if integral is None else integral.gains()


def load_rule_base(path: str | os.PathLike[str], controller: str | None = None) -> SugenoFIS:
    """One controller from a rule-base file; ``controller`` may be omitted when the file holds
    exactly one."""
    config = _load(path)
    if controller is None:
        if len(config.controllers) != 1:
            raise RuleBaseError([ConfigError(
                path, None, "controllers",
                f"holds {sorted(config.controllers)}: name the controller to load")])
        controller = next(iter(config.controllers))
    _controller(config, path, controller)
    return config.to_params()[controller]


def load_hover_controller(path: str | os.PathLike[str]) -> HoverController:
    """The hover controller of one rule-base file: its ``roll_pitch``, ``collective`` and
    ``yaw`` controllers, with the position integrators of the first two."""
    config = _load(path)
    missing = sorted({"roll_pitch", "collective", "yaw"} - set(config.controllers))
    if missing:
        raise RuleBaseError([ConfigError(path, None, "controllers",
                                         f"missing controllers {missing}")])
    bases = config.to_params()

    def gains(name: str) -> IntegralGains:
        integral = config.controllers[name].integral
        return IntegralGains.from_mapping(None if integral is None else integral.gains())

    return HoverController(bases["roll_pitch"], bases["collective"], bases["yaw"],
                           gains("roll_pitch"), gains("collective"))


def _input_doc(v: InputVariable) -> dict[str, Any]:
    doc: dict[str, Any] = {"name": v.name}
    if v.unit:
        doc["unit"] = v.unit
    doc["range"] = [v.lo, v.hi]
    if v.is_uniform_partition:
        doc["sets"] = v.size
        return doc
    sets = []
    for s in v.sets:
        if isinstance(s, Gaussian):
            sets.append({"shape": "gaussian", "mean": s.mean, "sigma": s.sigma, "label": s.label})
        else:
            sets.append({"shape": "triangular", "label": s.label, "points": [
                None if math.isinf(s.a) else s.a, s.b, None if math.isinf(s.c) else s.c]})
    doc["sets"] = sets
    return doc


def dump_rule_bases(controllers: Mapping[str, SugenoFIS], airframe: str = "",
                    outputs: Mapping[str, str] | None = None, header: str = "",
                    decimals: int = 6,
                    integrals: Mapping[str, Mapping[str, float]] | None = None) -> str:
    """The YAML text of a rule-base file (``header`` lines are written as ``#`` comments)."""
    doc: dict[str, Any] = {"kind": "rule_base"}
    if airframe:
        doc["airframe"] = airframe
    doc["controllers"] = {}
    for name, fis in controllers.items():
        spec: dict[str, Any] = {}
        if outputs and name in outputs:
            spec["output"] = outputs[name]
        spec["inputs"] = [_input_doc(v) for v in fis.inputs]
        spec["consequents"] = (np.round(fis.consequents, decimals) + 0.0).tolist()
        if integrals and name in integrals:
            spec["integral"] = {k: float(v) for k, v in integrals[name].items()}
        doc["controllers"][name] = spec
    body = yaml.safe_dump(doc, sort_keys=False, default_flow_style=None, width=100)
    comments = "".join(f"# {line}".rstrip() + "\n" for line in header.splitlines())
    return comments + body


register_kind("rule_base", RuleBaseConfig)
