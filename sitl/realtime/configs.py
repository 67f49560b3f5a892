"""The files a real-time run hands its processes: daemon configs and vehicle models.

A daemon reads its config from a file, and a ``sitl vehicle`` its model, so the run writes them
into its work directory with the links rewritten for loopback (vehicle link
``udpout:127.0.0.1:<vehicle port>``, bus bound to ``127.0.0.1:<bus port>`` sending to the radio):

* :func:`rewrite_config`: a daemon config file, with values set by dotted key first and every
  file it references made absolute (the end-to-end tests' fleets);
* :func:`write_config`: a config as a scenario resolved it (:mod:`sitl.scenario_load`: the
  entry's identity and flight plan, the scenario's overrides, every include read), dumped in
  full, so the daemon flies the very config the lockstep world gives its node, with its onboard
  log written into the run's directory (what ``sitl report`` reads after a field day);
* :func:`write_model`: a vehicle model as the scenario resolved it (its ``sensors.*`` and
  ``params.*`` overrides applied), for ``sitl vehicle --config``.

Both dumps read back equal to what was dumped (``companion.config`` and
:func:`sitl.model_params.load_vehicle` validate them again in the process that loads them).
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import Any

import yaml
from pydantic import TypeAdapter

from companion.config.loader import load_document
from sitl.realtime.processes import LOOPBACK

__all__ = ["rewrite_config", "write_config", "write_model"]

#: keys whose string values are file references (``{file: ...}`` includes, rule bases, signing)
FILE_KEYS = ("file", "key_file", "timestamp_file", "roll_pitch", "collective", "yaw")


def _absolute_refs(node: Any, base: Path, key: str | None = None) -> Any:
    """Copy of a YAML tree with file references made absolute."""
    if isinstance(node, dict):
        return {k: _absolute_refs(v, base, k) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_absolute_refs(v, base, key) for v in node]
    if isinstance(node, str) and key in FILE_KEYS:
        path = Path(node)
        return str(path if path.is_absolute() else (base / path).resolve())
    return node


def _loopback_links(data: dict[str, Any], vehicle_port: int, bus_port: int,
                    radio_port: int) -> None:
    links = data.setdefault("links", {})
    links.setdefault("vehicle", {})["connection"] = f"udpout:{LOOPBACK}:{vehicle_port}"
    bus = links.setdefault("bus", {})
    bus["bind"] = f"{LOOPBACK}:{bus_port}"
    bus["send_to"] = [f"{LOOPBACK}:{radio_port}"]


def _write(data: Any, target: Path) -> Path:
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return target


def rewrite_config(source: Path, target: Path, *, vehicle_port: int, bus_port: int,
                   radio_port: int, overrides: Mapping[str, Any] | None = None) -> Path:
    """Write ``source`` (a daemon config) to ``target`` with the vehicle link
    ``udpout:127.0.0.1:vehicle_port``, the bus bound to ``127.0.0.1:bus_port`` sending to
    ``127.0.0.1:radio_port``, and absolute file references. ``overrides`` sets values by dotted
    key first (``{"flight_plan.waypoints": [...]}``). Returns ``target``."""
    data = load_document(source).data
    for dotted, value in (overrides or {}).items():
        *parents, last = dotted.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
        node[last] = value
    data = _absolute_refs(data, Path(source).resolve().parent)
    _loopback_links(data, vehicle_port, bus_port, radio_port)
    return _write(data, target)


def write_config(cfg: Any, target: Path, *, vehicle_port: int, bus_port: int,
                 radio_port: int, onboard_dir: Path | None = None) -> Path:
    """Write a validated daemon config (``UgvConfig`` / ``UavConfig``) to ``target`` in full,
    with the loopback links of :func:`rewrite_config` and, given ``onboard_dir``, its onboard
    log (``logging.onboard``, docs/onboard-logs.md) on and written there. Returns ``target``."""
    data = cfg.model_dump(mode="json")
    _loopback_links(data, vehicle_port, bus_port, radio_port)
    if onboard_dir is not None:
        onboard = data.setdefault("logging", {}).setdefault("onboard", {})
        onboard.update(enabled=True, directory=str(Path(onboard_dir).resolve()))
    return _write(data, target)


def write_model(model: Any, target: Path) -> Path:
    """Write a :class:`sitl.model_params.VehicleConfig` to ``target`` as a vehicle-model file
    (``kind: vehicle_model``). Returns ``target``."""

    def dump(value: Any) -> Any:
        return TypeAdapter(type(value)).dump_python(value, by_alias=True, mode="json")

    data = {"kind": "vehicle_model", "model": model.model, "name": model.name,
            "params": dump(model.params), "sensors": dump(model.sensors)}
    return _write(data, target)
