"""Structured logs of a companion daemon: one JSON object per line on stdout.

journald stores the lines with the unit (``journalctl -u companion-ugv@2 -o cat`` gives them
back as they were written). :func:`setup_logging` routes every ``logging`` record through
:class:`JsonFormatter` (library records come out the same way); :class:`EventLog` writes events
with fields (``log.info("leader_lost", sysid=1, age=1.2)``) and throttles the ones a persisting
condition would repeat every loop.
"""

from __future__ import annotations

import json
import logging
import math
import sys
from typing import Any, TextIO

__all__ = ["EventLog", "JsonFormatter", "setup_logging"]

_RESERVED = frozenset(logging.LogRecord("", 0, "", 0, "", None, None).__dict__) | {"message"}


def _jsonable(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else str(value)
    if isinstance(value, (str, int, bool)) or value is None:
        return value
    if isinstance(value, dict):
        return {str(k): _jsonable(v) for k, v in value.items()}
    if isinstance(value, (list, tuple, set, frozenset)):
        return [_jsonable(v) for v in value]
    tolist = getattr(value, "tolist", None)
    if callable(tolist):
        return _jsonable(tolist())
    return str(value)


class JsonFormatter(logging.Formatter):
    """``{"ts": unix seconds, "level": ..., "logger": ..., "event": message, **fields}``.

    Fields come from ``extra=`` (any key not a standard LogRecord attribute). Non-finite floats
    and numpy values are made JSON-safe.
    """

    def format(self, record: logging.LogRecord) -> str:
        out: dict[str, Any] = {
            "ts": round(record.created, 6),
            "level": record.levelname.lower(),
            "logger": record.name,
            "event": record.getMessage(),
        }
        for key, value in record.__dict__.items():
            if key not in _RESERVED and not key.startswith("_"):
                out[key] = _jsonable(value)
        if record.exc_info:
            out["exception"] = self.formatException(record.exc_info)
        return json.dumps(out, separators=(",", ":"), allow_nan=False)


def setup_logging(level: int | str = logging.INFO, stream: TextIO | None = None) -> logging.Handler:
    """Route every ``logging`` record to ``stream`` (stdout) as JSON lines; returns the handler."""
    handler = logging.StreamHandler(sys.stdout if stream is None else stream)
    handler.setFormatter(JsonFormatter())
    root = logging.getLogger()
    for old in list(root.handlers):
        root.removeHandler(old)
    root.addHandler(handler)
    root.setLevel(level)
    return handler


class EventLog:
    """Events with fields: ``log.info("leader_lost", sysid=1, age=1.2)``.

    :meth:`throttled` emits an event at most once per ``period`` seconds per key (for conditions
    that persist across many loop iterations), counting what it suppressed.
    """

    def __init__(self, name: str) -> None:
        self.logger = logging.getLogger(name)
        self._last: dict[str, float] = {}
        self._suppressed: dict[str, int] = {}

    def event(self, level: int, event: str, **fields: Any) -> None:
        safe = {(f"{k}_" if k in _RESERVED else k): v for k, v in fields.items()}
        self.logger.log(level, event, extra=safe)

    def debug(self, event: str, **fields: Any) -> None:
        self.event(logging.DEBUG, event, **fields)

    def info(self, event: str, **fields: Any) -> None:
        self.event(logging.INFO, event, **fields)

    def warning(self, event: str, **fields: Any) -> None:
        self.event(logging.WARNING, event, **fields)

    def error(self, event: str, **fields: Any) -> None:
        self.event(logging.ERROR, event, **fields)

    def throttled(
        self, key: str, now: float, period: float, level: int, event: str, **fields: Any
    ) -> bool:
        last = self._last.get(key)
        if last is not None and now - last < period:
            self._suppressed[key] = self._suppressed.get(key, 0) + 1
            return False
        self._last[key] = now
        suppressed = self._suppressed.pop(key, 0)
        if suppressed:
            fields["suppressed"] = suppressed
        self.event(level, event, **fields)
        return True
