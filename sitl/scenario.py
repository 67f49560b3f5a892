"""The ``kind: scenario`` config kind: scenario files for ``companion check`` and ``sitl run``.

A scenario is validated with its schema (:mod:`sitl.scenario_config`) and then every vehicle's
daemon config and vehicle model with the scenario's overrides (:mod:`sitl.scenario_load`); this
module registers that whole check as the kind's loader. ``companion`` finds it through the
``hybrid_swarm.config_kinds`` entry point (it never imports ``sitl``). The schema's classes are
importable from here too.
"""

from __future__ import annotations

from companion.config.api import register_kind
from sitl.scenario_config import (
    BurstConfig,
    Expectation,
    FaultConfig,
    OverrideEntry,
    RadioConfig,
    ScenarioConfig,
    SwarmEntry,
    VehicleEntry,
)
from sitl.scenario_load import load_scenario

__all__ = [
    "BurstConfig",
    "Expectation",
    "FaultConfig",
    "OverrideEntry",
    "RadioConfig",
    "ScenarioConfig",
    "SwarmEntry",
    "VehicleEntry",
    "load_scenario",
]

register_kind("scenario", load_scenario)
