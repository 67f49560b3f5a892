"""COMMAND_LONG / COMMAND_INT / SET_MODE handling and the COMMAND_ACK answers.

:func:`handle_command` dispatches one command to a :class:`CommandTarget` (the vehicle) and
returns the MAV_RESULT to acknowledge with. Supported, as ArduPilot answers them:

==================================  ==========================================================
MAV_CMD_COMPONENT_ARM_DISARM (400)  param1 1 arm / 0 disarm; param2 21196 forces it
MAV_CMD_DO_SET_MODE (176)           param1 base mode (MAV_MODE_FLAG_CUSTOM_MODE_ENABLED),
                                    param2 custom mode (ArduPilot mode number)
MAV_CMD_SET_MESSAGE_INTERVAL (511)  param1 message id, param2 interval us (-1 off, 0 default)
MAV_CMD_GET_MESSAGE_INTERVAL (510)  answers MESSAGE_INTERVAL
MAV_CMD_REQUEST_MESSAGE (512)       param1 message id: sent once (AUTOPILOT_VERSION,
                                    HOME_POSITION and every streamed message)
MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES (520)  answers AUTOPILOT_VERSION
MAV_CMD_GET_HOME_POSITION (410)     answers HOME_POSITION
MAV_CMD_NAV_TAKEOFF (22)            copter only: param7 altitude above home, m (armed, GUIDED,
                                    on the ground; else MAV_RESULT_FAILED)
anything else                       MAV_RESULT_UNSUPPORTED
==================================  ==========================================================

SET_MODE (message 11) is acknowledged with COMMAND_ACK whose ``command`` is 11, as ArduPilot.
Commands that change state (arm, mode) are refused with MAV_RESULT_DENIED from a system id other
than SYSID_MYGCS when SYSID_ENFORCE is 1; requests that only read (messages, intervals) are
served to anyone, so a MAVSDK or MAVProxy instance under another id still sees the vehicle.
"""

from __future__ import annotations

import math
from typing import Protocol

from pymavlink.dialects.v20 import ardupilotmega as mavlink

FORCE_ARM_MAGIC = 21196

READ_ONLY_COMMANDS = frozenset({
    mavlink.MAV_CMD_SET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_GET_MESSAGE_INTERVAL,
    mavlink.MAV_CMD_REQUEST_MESSAGE,
    mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES,
    mavlink.MAV_CMD_GET_HOME_POSITION,
})


class CommandTarget(Protocol):
    """What a command handler needs from the vehicle."""

    def arm(self, now: float, force: bool) -> tuple[bool, str]:
        """Try to arm; (accepted, reason)."""

    def disarm(self, now: float, force: bool) -> tuple[bool, str]:
        """Try to disarm; (accepted, reason)."""

    def set_mode(self, custom_mode: int, now: float) -> bool:
        """Switch to ArduPilot mode number ``custom_mode``; False when unknown."""

    def set_message_interval(self, msgid: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL; False when the message is not supported."""

    def send_message_interval(self, msgid: int) -> None:
        """Send MESSAGE_INTERVAL for ``msgid``."""

    def send_now(self, msgid: int, now: float) -> bool:
        """Send message ``msgid`` once; False when it cannot be produced."""

    def takeoff(self, altitude: float, now: float) -> bool | None:
        """Take off to ``altitude`` m above home; None when the vehicle cannot."""


def _as_int(x: float) -> int | None:
    try:
        v = float(x)
    except (TypeError, ValueError):
        return None
    if not math.isfinite(v):
        return None
    return int(round(v))


def handle_command(target: CommandTarget, command: int, params: tuple[float, ...],
                   now: float, trusted: bool) -> int:
    """Execute one COMMAND_LONG/COMMAND_INT; the MAV_RESULT to acknowledge with.

    ``params`` are param1..param7; ``trusted`` tells whether the sender may change state.
    """
    p = list(params) + [0.0] * (7 - len(params))
    if command not in READ_ONLY_COMMANDS and not trusted:
        return mavlink.MAV_RESULT_DENIED

    if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
        want = _as_int(p[0])
        force = _as_int(p[1]) == FORCE_ARM_MAGIC
        if want == 1:
            ok, _ = target.arm(now, force)
        elif want == 0:
            ok, _ = target.disarm(now, force)
        else:
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED

    if command == mavlink.MAV_CMD_DO_SET_MODE:
        base = _as_int(p[0])
        custom = _as_int(p[1])
        if base is None or custom is None or not base & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED if target.set_mode(custom, now) else \
            mavlink.MAV_RESULT_FAILED

    if command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
        msgid = _as_int(p[0])
        interval = _as_int(p[1])
        if msgid is None or interval is None:
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED if target.set_message_interval(msgid, interval) \
            else mavlink.MAV_RESULT_FAILED

    if command == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
        msgid = _as_int(p[0])
        if msgid is None:
            return mavlink.MAV_RESULT_DENIED
        target.send_message_interval(msgid)
        return mavlink.MAV_RESULT_ACCEPTED

    if command == mavlink.MAV_CMD_REQUEST_MESSAGE:
        msgid = _as_int(p[0])
        if msgid is None:
            return mavlink.MAV_RESULT_DENIED
        return mavlink.MAV_RESULT_ACCEPTED if target.send_now(msgid, now) else \
            mavlink.MAV_RESULT_FAILED

    if command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
        target.send_now(mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, now)
        return mavlink.MAV_RESULT_ACCEPTED

    if command == mavlink.MAV_CMD_GET_HOME_POSITION:
        return mavlink.MAV_RESULT_ACCEPTED if target.send_now(
            mavlink.MAVLINK_MSG_ID_HOME_POSITION, now) else mavlink.MAV_RESULT_FAILED

    if command == mavlink.MAV_CMD_NAV_TAKEOFF:
        altitude = float(p[6])
        if not math.isfinite(altitude):
            return mavlink.MAV_RESULT_DENIED
        ok = target.takeoff(altitude, now)
        if ok is None:
            return mavlink.MAV_RESULT_UNSUPPORTED
        return mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_FAILED

    return mavlink.MAV_RESULT_UNSUPPORTED


def handle_set_mode(target: CommandTarget, base_mode: int, custom_mode: int, now: float,
                    trusted: bool) -> int:
    """The SET_MODE message; the MAV_RESULT for its COMMAND_ACK (command = 11)."""
    if not trusted:
        return mavlink.MAV_RESULT_DENIED
    if not int(base_mode) & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
        return mavlink.MAV_RESULT_DENIED
    return mavlink.MAV_RESULT_ACCEPTED if target.set_mode(int(custom_mode), now) else \
        mavlink.MAV_RESULT_FAILED
