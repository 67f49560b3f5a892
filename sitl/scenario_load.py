"""Loading a scenario: the file, a patch of it, and every vehicle's configs with its overrides.

:func:`load_scenario` reads a ``kind: scenario`` file, applies a patch (dotted paths of the
scenario document, from ``sitl run --set`` or a campaign's variants; a patch's ``overrides`` is
appended to the file's own list) and validates the result. Then it builds every vehicle's
daemon config (``configs/fleet/``, ``companion.config``) and vehicle model
(``configs/vehicles/``, :mod:`sitl.model_params`) as the scenario uses them: the identity its
entry gives it (``sysid:`` of a ``vehicles:`` entry, a ``swarms:`` member's id), the entry's
``flight_plan``, and the ``overrides:`` that select it, in order (:mod:`sitl.overrides`), and
validates each one. A bad override thus fails at load, before anything runs, with the scenario
file, the line and the dotted path (``x.yaml:42: overrides.1.set.formation.r_star: must be >
0``); a patched value has no line (``x.yaml: patch vehicles.0.start: ...``).

The vehicles (:class:`ScenarioVehicle`) are kept on the returned ``ScenarioConfig``;
:func:`scenario_vehicles` hands them to the world, which builds from them without loading the
configs again.
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from companion.config.api import validate_document
from companion.config.errors import ConfigError, ConfigErrors, display_path
from companion.config.loader import Document, Loc, load_document
from companion.config.uav import UavConfig
from companion.config.ugv import UgvConfig
from sitl.model_params import ModelParamsError, VehicleConfig, load_vehicle
from sitl.overrides import Origin, Patch, apply, attribute, dotted, parse_path, plain
from sitl.scenario_config import ScenarioConfig, SwarmEntry, VehicleEntry

__all__ = ["ScenarioVehicle", "load_scenario", "resolve_vehicles", "scenario_vehicles"]

#: The daemon config schemas a vehicle may use, by ``kind:``.
DAEMON_KINDS = {"ugv": UgvConfig, "uav": UavConfig}
#: First path segments that address the vehicle model; any other addresses the daemon config.
MODEL_SECTIONS = ("params", "sensors")

#: The origin (file, line, dotted label) of a location in the scenario document.
Where = Callable[[Loc], Origin]


@dataclass(frozen=True)
class ScenarioVehicle:
    """One vehicle of a scenario: its system id, the entry it comes from, its start (ENU m, as
    given) and heading (rad CCW from east), its validated daemon config and vehicle model."""

    sysid: int
    entry: VehicleEntry | SwarmEntry
    start: tuple[float, ...]
    heading: float
    config: Any
    model: VehicleConfig


def load_scenario(path: str | os.PathLike[str],
                  patch: Mapping[str, Any] | None = None) -> ScenarioConfig:
    """Load a scenario file with ``patch`` (dotted path of the scenario document -> value)
    applied, and validate it and every vehicle's configs (see the module docstring).

    Raises ``companion.config.ConfigErrors`` listing every problem as ``file:line: field:
    problem``.
    """
    document = load_document(path)
    kind = document.data.get("kind")
    if kind != "scenario":
        raise ConfigErrors([*document.problems,
                            document.error(("kind",), f"must be 'scenario' (got {kind!r})")])
    patched, patches, own, problems = _patched(document, patch or {})
    try:
        scenario = validate_document(patched, ScenarioConfig)
    except ConfigErrors as exc:
        if not patches:
            raise
        raise ConfigErrors(problems + attribute(exc.errors, document.path, patches,
                                                lambda: _errors(document, ScenarioConfig))
                           ) from None
    if problems:
        raise ConfigErrors(problems)
    where = _where(patched, patches, own)
    scenario._vehicles = (_key(scenario), resolve_vehicles(scenario, where))
    return scenario


def scenario_vehicles(scenario: ScenarioConfig) -> tuple[ScenarioVehicle, ...]:
    """The vehicles of ``scenario`` as :func:`load_scenario` resolved them; resolved now (errors
    without lines) for a scenario built in code or copied with other vehicles."""
    cached = scenario._vehicles
    if cached is None or cached[0] != _key(scenario):
        file = Path(f"<scenario {scenario.name}>")
        cached = (_key(scenario), resolve_vehicles(scenario,
                                                   lambda loc: Origin(file, None, dotted(loc))))
        scenario._vehicles = cached
    return cached[1]


def _key(scenario: ScenarioConfig) -> tuple[Any, ...]:
    return (scenario.vehicles, scenario.swarms, scenario.overrides)


def _errors(document: Document, schema: Any) -> list[ConfigError]:
    """The errors of ``document`` as ``schema`` (none when it is valid)."""
    try:
        validate_document(document, schema)
    except ConfigErrors as exc:
        return list(exc.errors)
    return []


# ---------------------------------------------------------------------------- the patch


def _patched(document: Document, patch: Mapping[str, Any]
             ) -> tuple[Document, list[Patch], int, list[ConfigError]]:
    """The scenario document with ``patch`` applied, the patches (for errors), the number of
    the file's own overrides (those after it are the patch's), and the patch's bad paths."""
    path = document.path
    data = dict(document.data)
    own = data.get("overrides", ())
    count = len(own) if isinstance(own, tuple) else 0
    applied: list[Patch] = []
    appended: list[Patch] = []
    errors: list[ConfigError] = []
    for key, value in patch.items():
        origin = Origin(path, None, f"patch {key}")
        if key == "overrides":
            if not isinstance(value, list | tuple):
                errors.append(origin.error("must be a list of overrides ({set: {...}})"))
                continue
            extra = plain(value)
            data["overrides"] = (own if isinstance(own, tuple) else ()) + extra
            appended += [Patch(("overrides", count + j), item,
                               Origin(path, None, f"patch overrides.{j}"))
                         for j, item in enumerate(extra)]
            continue
        try:
            applied.append(Patch(parse_path(key), value, origin))
        except ValueError as exc:
            errors.append(origin.error(str(exc)))
    patched, problems = apply(Document(path, data, document.lines, document.problems), applied)
    return patched, applied + appended, count, errors + problems


def _where(document: Document, patches: Sequence[Patch], own: int) -> Where:
    """Origins in the scenario document: the patch's values have no line."""
    path = document.path

    def where(loc: Loc) -> Origin:
        if len(loc) > 1 and loc[0] == "overrides" and isinstance(loc[1], int) and loc[1] >= own:
            return Origin(path, None, "patch " + dotted(("overrides", loc[1] - own, *loc[2:])))
        if any(loc[: len(p.loc)] == p.loc for p in patches):
            return Origin(path, None, "patch " + dotted(loc))
        return Origin(path, document.line_of(loc), dotted(loc))

    return where


# ---------------------------------------------------------------------------- the vehicles


@dataclass
class _Slot:
    """A vehicle being resolved: where its entry is, its identity and the patches for it."""

    entry: VehicleEntry | SwarmEntry
    id_loc: Loc
    sysid: Any
    start: tuple[float, ...]
    heading: float
    document: Document
    daemon: list[Patch] = field(default_factory=list)
    model: list[Patch] = field(default_factory=list)

    @property
    def role(self) -> Any:
        return self.document.data.get("role")


def resolve_vehicles(scenario: ScenarioConfig, where: Where) -> tuple[ScenarioVehicle, ...]:
    """Every vehicle of ``scenario`` (``vehicles:`` then ``swarms:``, in order) with its configs
    overridden and validated; ``where`` places errors in the scenario file. Raises
    ``ConfigErrors`` with every problem."""
    errors: list[ConfigError] = []
    slots = _slots(scenario, where, errors)
    for index, override in enumerate(scenario.overrides):
        chosen = [s for s in slots if _selects(override, s)]
        if not chosen:
            errors += _no_match(override, index, slots, where)
        for key, value in override.set.items():
            loc = parse_path(key)
            patch = Patch(loc, value, where(("overrides", index, "set", key)))
            for slot in chosen:
                (slot.model if loc[0] in MODEL_SECTIONS else slot.daemon).append(patch)
    errors += _duplicates(slots, where)
    checked: dict[Any, Any] = {}
    out = []
    for slot in slots:
        cfg = _daemon(slot, where, errors, checked)
        model = _model(slot, errors, checked)
        if cfg is not None and model is not None:
            out.append(ScenarioVehicle(int(cfg.vehicle.sysid), slot.entry, slot.start,
                                       slot.heading, cfg, model))
    if errors:
        raise ConfigErrors(errors)
    return tuple(out)


def _slots(scenario: ScenarioConfig, where: Where, errors: list[ConfigError]) -> list[_Slot]:
    documents: dict[Path, Document | None] = {}

    def document(path: Path) -> Document | None:
        if path not in documents:
            try:
                documents[path] = load_document(path)
            except ConfigErrors as exc:
                errors.extend(exc.errors)
                documents[path] = None
        return documents[path]

    slots = []
    for i, v in enumerate(scenario.vehicles):
        doc = document(v.config)
        if doc is None:
            continue
        sysid = v.sysid if v.sysid is not None else _get(doc.data, ("vehicle", "sysid"))
        slot = _Slot(v, ("vehicles", i, "sysid" if v.sysid is not None else "config"), sysid,
                     tuple(v.start), math.radians(v.heading_deg), doc)
        if v.sysid is not None:
            slot.daemon += _identity(doc, v.sysid, where(("vehicles", i, "sysid")))
        if v.flight_plan is not None:
            at = where(("vehicles", i, "flight_plan"))
            if doc.data.get("kind") == "uav":
                slot.daemon.append(Patch(("flight_plan",),
                                         v.flight_plan.model_dump(exclude_unset=True), at))
            else:
                errors.append(at.error(f"only for a UAV ({display_path(v.config)} is not a "
                                       "kind: uav config)"))
        slots.append(slot)
    poses = scenario.start_poses()
    for j, s in enumerate(scenario.swarms):
        doc = document(s.config)
        if doc is None:
            continue
        for k, _, start, heading in (p for p in poses if p[1] is s):
            id_loc = ("swarms", j, "first_sysid") if s.starts is None else ("swarms", j,
                                                                              "starts", k)
            slot = _Slot(s, id_loc, s.first_sysid + k, start, heading, doc)
            slot.daemon += _identity(doc, s.first_sysid + k, where(id_loc))
            slots.append(slot)
    return slots


def _identity(document: Document, sysid: int, origin: Origin) -> list[Patch]:
    """A copy of a template daemon config for vehicle ``sysid``: its own system id, signing
    link id and name ``<template name>-<sysid>``."""
    data = document.data
    patches = [Patch(("vehicle", "sysid"), sysid, origin)]
    name = _get(data, ("vehicle", "name"))
    if isinstance(name, str):
        patches.append(Patch(("vehicle", "name"), f"{name}-{sysid}", origin))
    if isinstance(_get(data, ("links", "bus", "signing")), dict):
        patches.append(Patch(("links", "bus", "signing", "link_id"), sysid, origin))
    return patches


def _get(data: Any, loc: Loc) -> Any:
    for key in loc:
        if not isinstance(data, dict):
            return None
        data = data.get(key)
    return data


def _selects(override: Any, slot: _Slot) -> bool:
    if override.role is not None:
        return bool(slot.role == override.role)
    if override.sysid is not None:
        return bool(slot.sysid == override.sysid)
    return True


def _no_match(override: Any, index: int, slots: Sequence[_Slot], where: Where
              ) -> list[ConfigError]:
    """The error of an override that selects no vehicle (none while a vehicle's role or id
    is unknown: its file's own error says why)."""
    if override.role is not None:
        if not all(isinstance(s.role, str) for s in slots):
            return []
        roles = ", ".join(sorted({s.role for s in slots}))
        return [where(("overrides", index, "role")).error(
            f"no vehicle of the scenario has role {override.role!r} (roles: {roles})")]
    if not all(isinstance(s.sysid, int) for s in slots):
        return []
    ids = ", ".join(str(s.sysid) for s in slots)
    return [where(("overrides", index, "sysid")).error(
        f"no vehicle of the scenario has system id {override.sysid} (ids: {ids})")]


def _duplicates(slots: Sequence[_Slot], where: Where) -> list[ConfigError]:
    """Two vehicles with one system id: an error at the second naming the first."""
    first: dict[int, _Slot] = {}
    out = []
    for slot in slots:
        if not isinstance(slot.sysid, int):
            continue
        other = first.setdefault(slot.sysid, slot)
        if other is slot:
            continue
        there = where(other.id_loc)
        at = f"{there.label} (line {there.line})" if there.line is not None else there.label
        out.append(where(slot.id_loc).error(f"system id {slot.sysid} is also used by {at}"))
    return out


def _daemon(slot: _Slot, where: Where, errors: list[ConfigError],
            checked: dict[Any, Any]) -> Any:
    """The slot's daemon config, patched and validated (None after adding its errors)."""
    doc = slot.document
    kind = doc.data.get("kind")
    schema = DAEMON_KINDS.get(kind) if isinstance(kind, str) else None
    if schema is None:
        loc = (*slot.id_loc[:2], "config")
        errors.append(where(loc).error(f"{display_path(doc.path)} is not a vehicle daemon "
                                       f"config (kind {kind!r}; expected ugv or uav)"))
        return None
    if not slot.daemon:
        key = ("daemon", doc.path)
        if key not in checked:
            checked[key] = _validated(doc, schema)
        cfg, problems = checked[key]
        errors.extend(problems)
        return cfg
    patched, unreachable = apply(doc, slot.daemon)
    errors.extend(unreachable)
    cfg, problems = _validated(patched, schema)
    if problems:
        errors.extend(attribute(problems, doc.path, slot.daemon,
                                lambda: _errors(doc, schema), f" for vehicle {slot.sysid}"))
    return cfg


def _validated(document: Document, schema: Any) -> tuple[Any, list[ConfigError]]:
    try:
        return validate_document(document, schema), []
    except ConfigErrors as exc:
        return None, list(exc.errors)


def _model(slot: _Slot, errors: list[ConfigError], checked: dict[Any, Any]) -> Any:
    """The slot's vehicle model, patched and validated (None after adding its errors)."""
    patches: dict[str, Patch] = {}
    for p in slot.model:
        patches.pop(dotted(p.loc), None)
        patches[dotted(p.loc)] = p
    path = slot.entry.model
    key = ("model", path, repr([(k, p.value) for k, p in patches.items()]))
    if key not in checked:
        try:
            checked[key] = (load_vehicle(path, {k: p.value for k, p in patches.items()}), [])
        except ModelParamsError as exc:
            checked[key] = (None, attribute(exc.errors, path, list(patches.values()),
                                            lambda: _model_errors(path)))
    model, problems = checked[key]
    errors.extend(problems)
    return model


def _model_errors(path: Path) -> list[ConfigError]:
    try:
        load_vehicle(path)
    except ModelParamsError as exc:
        return list(exc.errors)
    return []
