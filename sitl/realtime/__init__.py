"""Real-time runs: the radio, the simulated vehicles and the companion daemons as processes.

``sitl run --realtime SCENARIO`` (:func:`run_realtime`) and the end-to-end tests use the same
machinery, :class:`RealtimeFleet`. The parts, one job each:

=====================  ========================================================================
``members``            who takes part: :class:`MemberSpec`, :class:`Member`, a scenario's
                       vehicles (:func:`scenario_members`), the world and radio settings
``configs``            the daemon configs and vehicle models written for the processes
``commands``           the command lines of ``sitl radio``, ``sitl vehicle``, the daemons
``processes``          child processes, free loopback ports, the sd_notify listener
``fleet``              :class:`RealtimeFleet`: start, watch and end the processes
``bus_monitor``        the field bus heard from outside, probes of a vehicle's telemetry
``recording``          a vehicle's truth record (written by ``sitl vehicle --record``)
``tlogs``              a vehicle link's tlog (``sitl vehicle --tlog``) and the merged tlog
``traces``             a run as a :class:`sitl.trace.Trace` for the metrics and figures
``run``                ``sitl run --realtime``: run, judge, write the report
=====================  ========================================================================

``LOOPBACK``, ``ManagedProcess``, ``free_udp_ports``, ``rewrite_config`` and the names above are
importable from here.
"""

from __future__ import annotations

from sitl.realtime.configs import rewrite_config
from sitl.realtime.fleet import RealtimeFleet
from sitl.realtime.members import (
    Member,
    MemberSpec,
    RadioSettings,
    WorldSettings,
    scenario_members,
)
from sitl.realtime.processes import LOOPBACK, ManagedProcess, free_udp_ports
from sitl.realtime.run import run_realtime

__all__ = ["LOOPBACK", "ManagedProcess", "Member", "MemberSpec", "RadioSettings",
           "RealtimeFleet", "WorldSettings", "free_udp_ports", "rewrite_config", "run_realtime",
           "scenario_members"]
