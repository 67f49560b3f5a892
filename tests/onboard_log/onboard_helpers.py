"""Shared pieces of the onboard-log tests: frames, a clock, a log that records its events."""

from __future__ import annotations

import logging
from pathlib import Path

from companion.clock import SimClock
from companion.daemons.logs import EventLog
from companion.daemons.onboard_log import OnboardLog, TlogParts
from companion.link.dialect import hybridswarm as mavlink

#: the Unix time of the test clock's zero
EPOCH_S = 1_704_067_200.0
START = "20240101T000000.000Z"


def frame(sysid: int = 2, compid: int = 1, seq: int = 0, signed: bool = False) -> bytes:
    """The packed bytes of one HEARTBEAT from ``sysid``/``compid`` (``seq`` as its custom
    mode, so frames differ)."""
    mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    if signed:
        mav.signing.secret_key = bytes(range(32))
        mav.signing.link_id = 1
        mav.signing.sign_outgoing = True
    msg = mav.heartbeat_encode(mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
                               0, seq, mavlink.MAV_STATE_ACTIVE)
    return bytes(msg.pack(mav))


class Events(logging.Handler):
    """The events an :class:`EventLog` emitted: ``(name, fields)``."""

    def __init__(self, name: str) -> None:
        super().__init__()
        self.seen: list[tuple[str, dict]] = []
        self.logger = logging.getLogger(name)
        self.logger.addHandler(self)
        self.logger.setLevel(logging.INFO)
        self.log = EventLog(name)

    def emit(self, record: logging.LogRecord) -> None:
        fields = {k: v for k, v in record.__dict__.items() if k in ("path", "error", "records")}
        self.seen.append((record.getMessage(), fields))

    def named(self, event: str) -> list[dict]:
        return [f for name, f in self.seen if name == event]

    def close(self) -> None:
        self.logger.removeHandler(self)
        super().close()


def onboard(directory: Path, events: Events, clock: SimClock, *, sysid: int = 2,
            max_file: int = 1_000_000, max_total: int = 10_000_000, threaded: bool = False,
            start: str = START) -> OnboardLog:
    """An onboard log on ``clock`` in ``directory``."""
    parts = TlogParts(directory, sysid, start, max_file, max_total)
    return OnboardLog(parts, clock, EPOCH_S, events.log, threaded=threaded)
