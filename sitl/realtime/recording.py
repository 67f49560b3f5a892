"""The truth record of a real-time vehicle: written by ``sitl vehicle --record``, read by the run.

In lockstep the world samples every vehicle's true state at ``record_hz`` (``sitl.world.World
.record_unit``). In real time the state lives in the ``sitl vehicle`` processes, so each one
writes the same samples to a file of JSON lines (:class:`TruthRecorder`), one line per sample::

    {"t": 1234.567, "s": 12.34, "p": [x, y, z], "v": [vx, vy, vz], "h": heading,
     "c": crashed, "rpm": rotor_rpm, "o": [pwm of channels 1..16]}

``t`` is ``time.monotonic()`` of the sampling instant (CLOCK_MONOTONIC is one clock for every
process of the machine, so the run puts every vehicle and the bus monitor on one time axis),
``s`` the vehicle's simulated seconds, positions ENU metres around the field origin, heading
radians CCW from east (docs/architecture.md). The companion's view (its own estimate, a hover
target) is logged by its daemon's observer (:mod:`sitl.realtime.observed`). The file is flushed
about once a second and at close; :func:`read_truth` reads it back (a last line cut off by a kill is
skipped) as :class:`TruthSamples`.
"""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any, TextIO

import numpy as np

__all__ = ["TruthRecorder", "TruthSamples", "read_truth"]

#: seconds between flushes of the record file
FLUSH_EVERY_S = 1.0
#: the output channels recorded (MAVLink SERVO_OUTPUT_RAW's sixteen)
CHANNELS = range(1, 17)


class TruthRecorder:
    """Samples ``vehicle`` (a :class:`sitl.autopilot.SimVehicle`) at ``rate_hz`` of its
    simulated time into ``path``; call :meth:`sample` after each physics step."""

    def __init__(self, vehicle: Any, path: Path, rate_hz: float,
                 clock: Callable[[], float] = time.monotonic) -> None:
        if not rate_hz > 0:
            raise ValueError(f"record rate must be > 0, got {rate_hz}")
        self.vehicle = vehicle
        self.period = 1.0 / float(rate_hz)
        self.clock = clock
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._file: TextIO = open(self.path, "w", encoding="utf-8")  # noqa: SIM115 (close())
        self._next = 0.0
        self._next_flush = 0.0
        self.samples = 0

    def sample(self, sim_time: float) -> None:
        """Write a sample if ``sim_time`` (s) is a recording instant."""
        if sim_time + 1e-9 < self._next:
            return
        self._next += self.period
        if self._next <= sim_time:
            self._next = sim_time + self.period
        truth = self.vehicle.truth
        out = self.vehicle.outputs
        now = self.clock()
        line = {"t": round(now, 6), "s": round(float(sim_time), 6),
                "p": [round(float(x), 4) for x in truth.position],
                "v": [round(float(x), 4) for x in truth.velocity],
                "h": round(float(truth.heading), 5), "c": bool(truth.crashed),
                "rpm": round(float(truth.rotor_rpm), 1),
                "o": [int(out.get(ch, 0)) for ch in CHANNELS]}
        self._file.write(json.dumps(line, separators=(",", ":")) + "\n")
        self.samples += 1
        if now >= self._next_flush:
            self._file.flush()
            self._next_flush = now + FLUSH_EVERY_S

    def close(self) -> None:
        if not self._file.closed:
            self._file.close()


@dataclass
class TruthSamples:
    """One vehicle's recorded truth as arrays (times on the monotonic clock)."""

    times: np.ndarray  # (T,)
    sim_times: np.ndarray  # (T,)
    position: np.ndarray  # (T, 3)
    velocity: np.ndarray  # (T, 3)
    heading: np.ndarray  # (T,)
    crashed: np.ndarray  # (T,) bool
    rotor_rpm: np.ndarray  # (T,)
    outputs: np.ndarray  # (T, 16) pulse widths of channels 1..16

    def channel(self, ch: int) -> np.ndarray:
        """The pulse widths of output channel ``ch`` (1-based)."""
        return self.outputs[:, ch - 1].astype(float)


def read_truth(path: Path) -> TruthSamples:
    """The samples of a record file (empty arrays when it has none); a line that is not a
    whole JSON sample (the last one of a killed process) is skipped."""
    rows: list[dict[str, Any]] = []
    text = Path(path).read_text(encoding="utf-8") if Path(path).exists() else ""
    for line in text.splitlines():
        try:
            row = json.loads(line)
        except json.JSONDecodeError:
            continue
        if isinstance(row, dict) and {"t", "s", "p", "v", "h", "c", "rpm", "o"} <= set(row):
            rows.append(row)
    n = len(rows)

    def col(key: str, width: int | None = None) -> np.ndarray:
        values = np.asarray([r[key] for r in rows], dtype=float)
        return values.reshape(n, width) if width is not None else values.reshape(n)

    return TruthSamples(times=col("t"), sim_times=col("s"), position=col("p", 3),
                        velocity=col("v", 3), heading=col("h"),
                        crashed=col("c").astype(bool), rotor_rpm=col("rpm"),
                        outputs=col("o", len(CHANNELS)).astype(int))
