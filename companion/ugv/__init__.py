"""The pure UGV side: field vector -> Ackermann commands (:mod:`companion.ugv.drive`), the road
polyline of the convoy role (:mod:`companion.ugv.path`) and the per-vehicle companion core
(:mod:`companion.ugv.core`). No I/O and no clock reads: the daemon and the lockstep world feed
``now`` and the link's records in."""

from companion.ugv.core import (
    FormationTarget,
    UgvCore,
    UgvCoreParams,
    UgvCounters,
    UgvOutput,
    UgvState,
)
from companion.ugv.drive import (
    DriveCommand,
    DriveParams,
    drive_command,
    pulse_width,
    pursuit_steering,
    to_rc_pulses,
    to_velocity_target,
    turning_radius,
)
from companion.ugv.path import Polyline

__all__ = [
    "DriveCommand",
    "DriveParams",
    "FormationTarget",
    "Polyline",
    "UgvCore",
    "UgvCoreParams",
    "UgvCounters",
    "UgvOutput",
    "UgvState",
    "drive_command",
    "pulse_width",
    "pursuit_steering",
    "to_rc_pulses",
    "to_velocity_target",
    "turning_radius",
]
