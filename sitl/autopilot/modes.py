"""Flight-mode numbers the emulated autopilot reports in HEARTBEAT.custom_mode.

Rover (MAV_TYPE_GROUND_ROVER): ArduPilot Rover's numbers. Implemented: MANUAL (0: RC overrides
through Rover's input dead zones to the steering and throttle servos, ``rover_io.py``), HOLD (4:
throttle 0, steering centred, as ModeHold::update), GUIDED (15: SET_POSITION_TARGET_LOCAL_NED,
see ``guided.py``). The other
Rover numbers are known (for names) but refused by DO_SET_MODE / SET_MODE.

Helicopter (MAV_TYPE_HELICOPTER): ArduCopter's numbers, because that is what a ground station
or MAVSDK decodes for a helicopter. Both implemented modes are *passthrough*: every RC override
goes straight to its servo (swash 1-3, tail gyro 4, ESC 8), since the companion computer is the
flight controller in this project. STABILIZE (0, the boot mode, MAVSDK "Stabilized") and ACRO
(1, MAVSDK "Acro") behave the same; the distinction is kept only so a companion can tell its
ground station which of its own loops it is running.

Notional copter (MAV_TYPE_QUADROTOR, ``sitl.copter``): ArduCopter's numbers; implemented
STABILIZE (0), GUIDED (4), LAND (9) and BRAKE (17), see ``copter.py``.
"""

from __future__ import annotations

ROVER_MODES: dict[int, str] = {
    0: "MANUAL", 1: "ACRO", 3: "STEERING", 4: "HOLD", 5: "LOITER", 6: "FOLLOW", 7: "SIMPLE",
    8: "DOCK", 9: "CIRCLE", 10: "AUTO", 11: "RTL", 12: "SMART_RTL", 15: "GUIDED",
    16: "INITIALISING",
}
ROVER_IMPLEMENTED = frozenset({0, 4, 15})
ROVER_MANUAL, ROVER_HOLD, ROVER_GUIDED = 0, 4, 15

COPTER_MODES: dict[int, str] = {
    0: "STABILIZE", 1: "ACRO", 2: "ALT_HOLD", 3: "AUTO", 4: "GUIDED", 5: "LOITER", 6: "RTL",
    9: "LAND", 16: "POSHOLD", 17: "BRAKE",
}
HELI_IMPLEMENTED = frozenset({0, 1})
HELI_STABILIZE, HELI_ACRO = 0, 1
COPTER_IMPLEMENTED = frozenset({0, 4, 9, 17})


def mode_table(kind: str) -> dict[int, str]:
    """Mode names by number for ``kind`` ("rover", "heli" or "copter")."""
    return ROVER_MODES if kind == "rover" else COPTER_MODES


def implemented(kind: str) -> frozenset[int]:
    """Mode numbers that ``kind`` accepts."""
    if kind == "rover":
        return ROVER_IMPLEMENTED
    return COPTER_IMPLEMENTED if kind == "copter" else HELI_IMPLEMENTED


def mode_name(kind: str, number: int) -> str:
    """Name of mode ``number`` for ``kind`` (``MODE<n>`` when unknown)."""
    return mode_table(kind).get(number, f"MODE{number}")


def mode_number(kind: str, name: str) -> int | None:
    """Number of the mode called ``name`` (case-insensitive), None when unknown."""
    wanted = name.strip().upper()
    for number, n in mode_table(kind).items():
        if n == wanted:
            return number
    return None
