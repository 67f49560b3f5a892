"""Faults injected into a lockstep run from a scenario's ``faults:`` list.

Each fault starts at ``at_s`` and ends ``duration_s`` later (docs/failsafes.md):

* ``gps_glitch``: the vehicle's GPS reports its position offset by ``offset_m`` while claiming a
  good 3-D fix, reached at once or, with ``ramp_s``, growing linearly over that long (a slow
  drift; ``sitl.sensors.GPS.inject_glitch``);
* ``silence``: the vehicle's companion sends nothing on the field bus (a leader gone quiet);
* ``radio_loss``: nothing the vehicle sends arrives, and nothing reaches it;
* ``stop_dead``: the vehicle's drive fails: its autopilot outputs neutral whatever it is told;
* ``gps_loss``: the vehicle's GPS reports no fix (fix type 0) and stops updating its position
  (``sitl.sensors.GPS.inject_loss``); the autopilot's filter dead-reckons, GPS_RAW_INT reports
  the lost fix and the companion's state turns invalid.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class FaultSchedule:
    """Starts and ends the scenario's faults as simulated time passes."""

    def __init__(self, world: Any, faults: Iterable[Any]) -> None:
        self.world = world
        self.pending = sorted(faults, key=lambda f: f.at_s)
        self.active: list[tuple[float, Any]] = []
        self.log: list[tuple[float, str, int, str]] = []
        for f in self.pending:
            if f.sysid not in world.units:
                raise ValueError(f"fault {f.type} names vehicle {f.sysid}, which the scenario "
                                 "does not have")

    def update(self, now: float) -> None:
        while self.pending and self.pending[0].at_s <= now:
            fault = self.pending.pop(0)
            self._apply(fault, True, now)
            self.active.append((fault.at_s + fault.duration_s, fault))
        for end, fault in list(self.active):
            if end <= now:
                self.active.remove((end, fault))
                self._apply(fault, False, now)

    def _apply(self, fault: Any, on: bool, now: float) -> None:
        world = self.world
        unit = world.units[fault.sysid]
        self.log.append((now, fault.type, fault.sysid, "start" if on else "end"))
        if fault.type == "gps_glitch":
            if on:
                unit.sim.sensors["gps"].inject_glitch(fault.offset_m, fault.duration_s, start=now,
                                                      ramp=fault.ramp_s)
        elif fault.type == "gps_loss":
            if on:
                unit.sim.sensors["gps"].inject_loss(fault.duration_s, start=now)
        elif fault.type == "silence":
            world.mute(fault.sysid, on)
        elif fault.type == "radio_loss":
            world.mute(fault.sysid, on)
            world.deafen(fault.sysid, on)
        elif fault.type == "stop_dead":
            unit.sim.model = _DeadDrive(unit.sim.model) if on else unit.sim.model.model


class _DeadDrive:
    """A vehicle model whose servos no longer respond: every channel sits at neutral."""

    def __init__(self, model: Any) -> None:
        self.model = model

    def step(self, dt: float, pulses: dict[int, int]) -> None:
        self.model.step(dt, dict.fromkeys(pulses, 1500))

    def __getattr__(self, name: str) -> Any:
        return getattr(self.model, name)
