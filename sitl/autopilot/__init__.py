"""The MAVLink 2 autopilot emulation each simulated vehicle speaks.

``SimVehicle`` (alias ``Autopilot``, the name in docs/architecture.md) wraps a physics model and its
sensors and answers on a byte endpoint; ``memory_pair`` / ``MavConnectionEndpoint`` are the two
kinds of endpoint; the protocol pieces live in ``streams``, ``params``, ``commands``, ``rc``,
``guided`` and ``modes``.
"""

from sitl.autopilot.link import ByteEndpoint, MavConnectionEndpoint, MemoryEndpoint, memory_pair
from sitl.autopilot.vehicle import Autopilot, NavEstimate, SimVehicle

__all__ = ["Autopilot", "ByteEndpoint", "MavConnectionEndpoint", "MemoryEndpoint", "NavEstimate",
           "SimVehicle", "memory_pair"]
