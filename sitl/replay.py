"""The simulated stack on its own: a lockstep world whose companions are replayed, not run.

:func:`record_traffic` runs a world and keeps, for every companion step, the bytes the node wrote
to its vehicle link and to the field bus, with the view the world records of it (its own state
estimate, its last output, the formation it steered by). :func:`replay` puts a
:class:`ReplayedNode` in place of every node of a fresh world of the same scenario: at each of
its steps it writes the recorded bytes and nothing else, and throws away unread what its vehicle
and the radio delivered to it.

The vehicles are deterministic for a seed and their input bytes, so the replayed world flies
exactly the recorded flight (the same true states, the same frames on every link; tested); what
it costs is the simulated stack alone: the vehicle models, the emulated autopilots (parsing the
commands, physics, sensors, navigation filter, telemetry) and the radio, without the companions'
decoding and control. That is the speed of the SITL as a rehearsal tool, measured in
``benchmarks/`` beside the speed of the whole world with its companions.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from companion.link.transport import MemoryEndpoint

__all__ = ["NodeStep", "RecordedNode", "ReplayedNode", "record_traffic", "replay"]


@dataclass(slots=True)
class NodeStep:
    """What one companion step wrote, and the view of it the world records."""

    to_vehicle: list[bytes] = field(default_factory=list)
    to_bus: list[bytes] = field(default_factory=list)
    own: Any = None
    last_output: Any = None
    formation_in_use: Any = None


class RecordedNode:
    """Wraps a node: steps it, and keeps what each step wrote (:class:`NodeStep`)."""

    def __init__(self, node: Any, vehicle: MemoryEndpoint, bus: MemoryEndpoint) -> None:
        self.node = node
        self.steps: list[NodeStep] = []
        self._current: NodeStep | None = None
        vehicle.deliver = self._tee(vehicle.deliver, "to_vehicle")
        bus.deliver = self._tee(bus.deliver, "to_bus")

    def _tee(self, deliver: Callable[[bytes], None] | None,
             channel: str) -> Callable[[bytes], None]:
        if deliver is None:
            raise ValueError("a recorded endpoint must deliver somewhere")

        def send(data: bytes) -> None:
            if self._current is None:
                raise RuntimeError(f"the node wrote to its {channel[3:]} link outside a step")
            getattr(self._current, channel).append(data)
            deliver(data)

        return send

    def step(self, now: float) -> Any:
        self._current = NodeStep()
        try:
            out = self.node.step(now)
        finally:
            rec = self._current
            self._current = None
        node = self.node
        rec.own = node.own
        rec.last_output = getattr(node, "last_output", None)
        rec.formation_in_use = getattr(node, "formation_in_use", None)
        self.steps.append(rec)
        return out

    def __getattr__(self, name: str) -> Any:
        return getattr(self.node, name)


class ReplayedNode:
    """Stands in for a node: each :meth:`step` writes the next recorded step's bytes.

    What the vehicle and the radio deliver to it is discarded unread. Past the end of the
    recording it raises (a replay longer than its recording would fly without commands).
    """

    def __init__(self, steps: list[NodeStep], vehicle: MemoryEndpoint, bus: MemoryEndpoint,
                 throttle_channel: int | None = None) -> None:
        self.steps = steps
        self.vehicle = vehicle
        self.bus = bus
        if throttle_channel is not None:
            self.throttle_channel = throttle_channel
        self._next = 0
        self.own: Any = steps[0].own if steps else None
        self.last_output: Any = None
        self.formation_in_use: Any = None
        #: chunks the vehicle and the radio delivered, discarded unread
        self.discarded = 0

    def step(self, now: float) -> Any:
        if self._next >= len(self.steps):
            raise RuntimeError(f"the recording ends after {len(self.steps)} steps")
        rec = self.steps[self._next]
        self._next += 1
        self.discarded += self.vehicle.discard() + self.bus.discard()
        write = self.vehicle.write
        for data in rec.to_vehicle:
            write(data)
        write = self.bus.write
        for data in rec.to_bus:
            write(data)
        self.own = rec.own
        self.last_output = rec.last_output
        self.formation_in_use = rec.formation_in_use
        return rec.last_output


def record_traffic(world: Any, seconds: float) -> dict[int, list[NodeStep]]:
    """Run ``world`` (a fresh :class:`~sitl.world.World`) for ``seconds`` and return, per system
    id, what its companion wrote at each of its steps."""
    recorders: dict[int, RecordedNode] = {}
    for sysid, unit in world.units.items():
        recorders[sysid] = RecordedNode(unit.node, unit.node.links.vehicle, unit.bus)
        unit.node = recorders[sysid]
    try:
        world.run(seconds)
    finally:
        for sysid, unit in world.units.items():
            unit.node = recorders[sysid].node
    return {sysid: rec.steps for sysid, rec in recorders.items()}


def replay(world: Any, traffic: dict[int, list[NodeStep]]) -> None:
    """Put a :class:`ReplayedNode` of ``traffic`` in place of every node of ``world`` (a fresh
    world of the scenario the traffic was recorded in; then ``world.run`` as usual)."""
    if set(traffic) != set(world.units):
        raise ValueError(f"the recording has vehicles {sorted(traffic)}, the world "
                         f"{sorted(world.units)}")
    for sysid, unit in world.units.items():
        node = unit.node
        unit.node = ReplayedNode(traffic[sysid], node.links.vehicle, unit.bus,
                                 getattr(node, "throttle_channel", None))
