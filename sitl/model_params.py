"""Vehicle-model files: ``configs/vehicles/*.yaml`` -> :class:`VehicleConfig`, and the model.

File format (one vehicle model per file)::

    kind: vehicle_model          # required, exactly this
    model: rover                 # rover | heli | copter
    name: Traxxas E-Maxx         # free text, optional
    params:                      # RoverParams, HeliParams or CopterParams fields; omitted
      wheelbase_m: 0.335         # fields take defaults
      ...
    sensors:                     # optional, SensorParams (gps, imu, compass, baro)
      gps: {rate_hz: 5.0, ...}

The parameter classes are :mod:`sitl.vehicle_params`; the file is read and validated by
``companion.config`` like every other config (:func:`companion.config.loader.parse_document`,
:func:`companion.config.api.validate_document`), so its problems are ``file:line: field:
problem`` errors with the same wording, and ``companion check`` checks the ``vehicle_model``
kind (registered here; ``companion`` finds this module through the ``hybrid_swarm.config_kinds``
entry point, as it never imports ``sitl``).
"""

from __future__ import annotations

import os
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

from pydantic import BeforeValidator, Field

from companion.config.api import register_kind, validate_document
from companion.config.errors import ConfigError, ConfigErrors
from companion.config.loader import Document, Loc, parse_document
from companion.config.types import ConfigModel
from sitl.copter import Copter
from sitl.heli import Helicopter
from sitl.overrides import parse_field, parse_path, plain, set_path
from sitl.rover import Rover
from sitl.vehicle_params import (
    BaroParams,
    CompassParams,
    CopterParams,
    GPSParams,
    HeliParams,
    IMUParams,
    RoverParams,
    SensorParams,
    WindParams,
)

__all__ = [
    "BaroParams",
    "CompassParams",
    "CopterParams",
    "GPSParams",
    "HeliParams",
    "IMUParams",
    "ModelParamsError",
    "RoverParams",
    "SensorParams",
    "VehicleConfig",
    "WindParams",
    "create_model",
    "load_vehicle",
    "parse_vehicle",
]

class ModelParamsError(ConfigErrors):
    """Every problem of a vehicle-model file (or its patched form): ``companion.config``'s
    :class:`~companion.config.errors.ConfigErrors`, so ``file``, ``line``, ``field`` and
    ``message`` are the first problem's and ``str()`` lists them all as ``file:line: field:
    message``."""


@dataclass(frozen=True)
class VehicleConfig:
    """One parsed ``configs/vehicles/*.yaml`` file."""

    model: str
    name: str
    params: RoverParams | HeliParams | CopterParams
    sensors: SensorParams
    source: str


def _section(value: Any) -> Any:
    """An empty section (``params:`` with nothing under it) is one with every default."""
    return {} if value is None else value


Section = BeforeValidator(_section)


class _ModelFile(ConfigModel):
    """The keys of every vehicle-model file; ``params`` is a mapping until ``model`` is known."""

    kind: Literal["vehicle_model"]
    model: Literal["rover", "heli", "copter"]
    name: str | None = None
    params: Annotated[dict[str, Any], Section] = Field(default_factory=dict)
    sensors: Annotated[SensorParams, Section] = Field(default_factory=SensorParams)


class _RoverFile(_ModelFile):
    params: Annotated[RoverParams, Section] = Field(default_factory=RoverParams)


class _HeliFile(_ModelFile):
    params: Annotated[HeliParams, Section] = Field(default_factory=HeliParams)


class _CopterFile(_ModelFile):
    params: Annotated[CopterParams, Section] = Field(default_factory=CopterParams)


_FILES: dict[Any, type[_ModelFile]] = {"rover": _RoverFile, "heli": _HeliFile,
                                       "copter": _CopterFile}


def _patched(document: Document, patch: Mapping[str, Any]) -> tuple[Document, list[Loc]]:
    """``document`` with ``patch`` (dotted path -> value) set, and the patched locations; the
    lines of what a patch replaced are forgotten."""
    data = document.data
    patched: list[Loc] = []
    for key, value in patch.items():
        try:
            patched.append(parse_path(key))
            data = set_path(data, patched[-1], plain(value), document.base_dir)
        except ValueError as exc:
            raise ModelParamsError([ConfigError(document.path, None, key, str(exc))]) from None
    lines = {loc: line for loc, line in document.lines.items()
             if not any(loc[: len(p)] == p and len(loc) > len(p) for p in patched)}
    return Document(document.path, data, lines, document.problems), patched


def _unlined(errors: tuple[ConfigError, ...], patched: list[Loc]) -> list[ConfigError]:
    """``errors`` with no line where they concern a patched value (it is not in the file)."""
    out = []
    for error in errors:
        loc = parse_field(error.field)
        if loc and any(loc[: len(p)] == p[: len(loc)] for p in patched):
            error = ConfigError(error.file, None, error.field, error.message)
        out.append(error)
    return out


def parse_vehicle(text: str, source: str = "<string>",
                  patch: Mapping[str, Any] | None = None) -> VehicleConfig:
    """Parse the YAML text of a vehicle-model file; ``source`` names it in errors.

    ``patch`` maps dotted paths (``sensors.gps.rate_hz``, ``params.mass_kg``) to values set in
    the document before it is validated (:func:`sitl.overrides.set_path`); an error at a
    patched value carries no line (the value is not in the file). Raises
    :class:`ModelParamsError` listing every problem.
    """
    try:
        document = parse_document(text, source)
    except ConfigErrors as exc:
        raise ModelParamsError(exc.errors) from None
    document, patched = _patched(document, patch or {})
    try:
        cfg = validate_document(document, _FILES.get(document.data.get("model"), _ModelFile))
    except ConfigErrors as exc:
        raise ModelParamsError(_unlined(exc.errors, patched)) from None
    return VehicleConfig(model=cfg.model, name=cfg.model if cfg.name is None else cfg.name,
                         params=cfg.params, sensors=cfg.sensors, source=source)


def load_vehicle(path: str | os.PathLike[str],
                 patch: Mapping[str, Any] | None = None) -> VehicleConfig:
    """Load and validate one ``configs/vehicles/*.yaml`` file, with ``patch`` (dotted path ->
    value, see :func:`parse_vehicle`) applied first: a scenario's overrides of the model."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ModelParamsError([ConfigError(p, None, "", "file not found")]) from None
    except OSError as exc:
        raise ModelParamsError([ConfigError(p, None, "", f"cannot read: {exc.strerror}")]
                               ) from None
    return parse_vehicle(text, str(p), patch)


def create_model(config: VehicleConfig, position: Any = (0.0, 0.0, 0.0), heading: float = 0.0,
                 rng: Any = None, wind: Any = None) -> Any:
    """Build the model a config describes: ``sitl.rover.Rover``, ``sitl.heli.Helicopter`` or
    ``sitl.copter.Copter``.

    ``position`` is ENU metres, ``heading`` radians CCW from east. ``wind`` is the world's
    ``sitl.wind.WindField`` the aircraft fly in; without it an aircraft has a field of its own
    from ``params.wind``, seeded by ``rng`` (a ``numpy.random.Generator``). The rover feels no
    wind.
    """
    if config.model == "rover":
        return Rover(config.params, position=position, heading=heading)
    if config.model == "copter":
        return Copter(config.params, position=position, heading=heading, rng=rng, wind=wind)
    return Helicopter(config.params, position=position, heading=heading, rng=rng, wind=wind)


register_kind("vehicle_model", load_vehicle)
