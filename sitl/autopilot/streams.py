"""Telemetry stream scheduling: per-message intervals, SET_MESSAGE_INTERVAL, REQUEST_DATA_STREAM.

Each periodic message has an interval (seconds, or ``None`` when off) and a next-due time. The
vehicle asks :meth:`StreamScheduler.due` every step which messages to send now. Two ways to
change a rate, as on ArduPilot:

* ``MAV_CMD_SET_MESSAGE_INTERVAL`` (per message): interval in microseconds, ``-1`` stops it,
  ``0`` restores the default rate; ``MAV_CMD_GET_MESSAGE_INTERVAL`` answers with
  ``MESSAGE_INTERVAL`` (interval ``-1`` when off, ``0`` when the message is unknown).
* ``REQUEST_DATA_STREAM`` (legacy groups, ArduPilot's SRx_* grouping): ``start_stop`` 1 sets every
  message of the group to ``req_message_rate`` Hz, ``start_stop`` 0 (or a rate of 0) stops them.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping

from pymavlink.dialects.v20 import ardupilotmega as mavlink

# ArduPilot's grouping of the messages this emulation sends, by MAV_DATA_STREAM id.
DATA_STREAMS: dict[int, tuple[int, ...]] = {
    mavlink.MAV_DATA_STREAM_RAW_SENSORS: (mavlink.MAVLINK_MSG_ID_SCALED_IMU,),
    mavlink.MAV_DATA_STREAM_EXTENDED_STATUS: (
        mavlink.MAVLINK_MSG_ID_SYS_STATUS,
        mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
    ),
    mavlink.MAV_DATA_STREAM_RC_CHANNELS: (
        mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
        mavlink.MAVLINK_MSG_ID_RC_CHANNELS,
    ),
    mavlink.MAV_DATA_STREAM_POSITION: (
        mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
        mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    ),
    mavlink.MAV_DATA_STREAM_EXTRA1: (mavlink.MAVLINK_MSG_ID_ATTITUDE,),
    mavlink.MAV_DATA_STREAM_EXTRA3: (mavlink.MAVLINK_MSG_ID_SYSTEM_TIME,),
}

# Default rates in Hz (0 = off until requested), roughly ArduPilot SITL with SRx defaults.
# SYSTEM_TIME is in SRx_EXTRA3, whose default is 1 Hz on Rover (AP_MAV_DEFAULT_STREAM_RATE_EXTRA3
# in GCS_MAVLink_Parameters.cpp; Copter builds default every SRx to 0 and rely on the ground
# station's REQUEST_DATA_STREAM, which this one table does not model per vehicle).
DEFAULT_RATES_HZ: dict[int, float] = {
    mavlink.MAVLINK_MSG_ID_HEARTBEAT: 1.0,
    mavlink.MAVLINK_MSG_ID_SYS_STATUS: 1.0,
    mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: 5.0,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 10.0,
    mavlink.MAVLINK_MSG_ID_ATTITUDE: 10.0,
    mavlink.MAVLINK_MSG_ID_SCALED_IMU: 10.0,
    mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: 4.0,
    mavlink.MAVLINK_MSG_ID_RC_CHANNELS: 4.0,
    mavlink.MAVLINK_MSG_ID_HOME_POSITION: 0.0,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}

MAX_RATE_HZ = 400.0


class StreamScheduler:
    """Which periodic messages are due, and at what rate each one runs.

    ``supported`` is the set of message ids the vehicle can encode; requests for other ids are
    refused (``set_interval`` returns False).
    """

    def __init__(self, defaults_hz: Mapping[int, float] | None = None,
                 supported: Iterable[int] | None = None) -> None:
        self.defaults_hz = dict(DEFAULT_RATES_HZ if defaults_hz is None else defaults_hz)
        self.supported = set(self.defaults_hz if supported is None else supported)
        self._interval: dict[int, float | None] = {}
        self._next: dict[int, float] = {}
        #: no message is due before this (``due`` is then a single comparison); -inf after a
        #: rate change, which ``due`` recomputes
        self._soonest = -math.inf
        for msgid in self.supported:
            self._interval[msgid] = self._default_interval(msgid)

    def _default_interval(self, msgid: int) -> float | None:
        rate = self.defaults_hz.get(msgid, 0.0)
        return 1.0 / rate if rate > 0 else None

    def interval(self, msgid: int) -> float | None:
        """Current interval in seconds, ``None`` when the message is off or unknown."""
        return self._interval.get(msgid)

    def rate_hz(self, msgid: int) -> float:
        """Current rate in Hz (0 when off)."""
        iv = self._interval.get(msgid)
        return 0.0 if iv is None else 1.0 / iv

    def set_interval(self, msgid: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL semantics; True when accepted."""
        if msgid not in self.supported:
            return False
        if interval_us == -1:
            interval = None
        elif interval_us == 0:
            interval = self._default_interval(msgid)
        elif interval_us > 0:
            interval = max(float(interval_us) * 1e-6, 1.0 / MAX_RATE_HZ)
        else:
            return False
        self._set(msgid, interval)
        return True

    def _set(self, msgid: int, interval: float | None) -> None:
        """A new interval restarts the message's schedule; the one it has already leaves its phase
        alone (a companion repeating its requests every few seconds must not shift the stream
        it controls by)."""
        old = self._interval.get(msgid)
        if interval == old or (interval is not None and old is not None
                               and abs(interval - old) < 1e-9):
            return
        self._interval[msgid] = interval
        self._next.pop(msgid, None)
        self._soonest = -math.inf

    def set_rate_hz(self, msgid: int, rate_hz: float) -> bool:
        """Set a rate in Hz (0 stops the message)."""
        if msgid not in self.supported:
            return False
        self._set(msgid, None if rate_hz <= 0 else max(1.0 / rate_hz, 1.0 / MAX_RATE_HZ))
        return True

    def request_data_stream(self, stream_id: int, rate_hz: int, start: bool) -> bool:
        """REQUEST_DATA_STREAM semantics; True when the stream id is known."""
        if stream_id == mavlink.MAV_DATA_STREAM_ALL:
            ids = [m for group in DATA_STREAMS.values() for m in group]
        elif stream_id in DATA_STREAMS:
            ids = list(DATA_STREAMS[stream_id])
        else:
            return False
        for msgid in ids:
            if msgid in self.supported:
                self.set_rate_hz(msgid, float(rate_hz) if start else 0.0)
        return True

    def due(self, now: float) -> list[int]:
        """Message ids to send at ``now``; each one's next slot is advanced by its interval.

        A message keeps its phase (``next += interval``) so a rate holds on average whatever the
        caller's step, but never bursts to catch up after a long gap.
        """
        if now + 1e-9 < self._soonest:
            return []
        out: list[int] = []
        nexts = self._next
        soonest = math.inf
        for msgid, iv in self._interval.items():
            if iv is None:
                continue
            nxt = nexts.get(msgid)
            if nxt is None or now + 1e-9 >= nxt:
                out.append(msgid)
                base = now if nxt is None or now - nxt > iv else nxt
                nxt = nexts[msgid] = base + iv
            if nxt < soonest:
                soonest = nxt
        self._soonest = soonest
        return out

    def message_interval_us(self, msgid: int) -> int:
        """The MESSAGE_INTERVAL answer: microseconds, -1 when off, 0 when unknown."""
        if msgid not in self.supported:
            return 0
        iv = self._interval.get(msgid)
        return -1 if iv is None else int(round(iv * 1e6))
