"""The MAVLink 2 autopilot emulation each simulated vehicle speaks.

``SimVehicle`` (alias ``Autopilot``, the name in docs/architecture.md) wraps a physics model and its
sensors and answers on a byte endpoint; ``memory_pair`` / ``MavConnectionEndpoint`` are the two
kinds of endpoint. Its parts: ``receive`` (parsing, the dispatch table), ``nav`` (the navigation
filter), ``telemetry`` (the messages it sends), ``kinds`` (one class per vehicle kind: outputs,
pre-arm checks, guided targets); the protocol pieces live in ``streams``, ``params``,
``commands``, ``rc``, ``guided``, ``copter``, ``modes``, ``mission`` and ``ftp``.
"""

from sitl.autopilot.link import ByteEndpoint, MavConnectionEndpoint, MemoryEndpoint, memory_pair
from sitl.autopilot.vehicle import Autopilot, NavEstimate, SimVehicle

__all__ = ["Autopilot", "ByteEndpoint", "MavConnectionEndpoint", "MemoryEndpoint", "NavEstimate",
           "SimVehicle", "memory_pair"]
