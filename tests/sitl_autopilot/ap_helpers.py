"""Lockstep harness for the autopilot tests: a SimVehicle and a pymavlink "ground station"
joined by an in-memory pipe carrying real MAVLink 2 bytes."""

from __future__ import annotations

import math
import socket
from collections import defaultdict
from pathlib import Path

import numpy as np
import pymap3d
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair
from sitl.model_params import HeliParams, create_model, load_vehicle
from sitl.truth import Truth

ORIGIN = (47.3977, 8.5456, 488.0)
REPO = Path(__file__).resolve().parents[2]
ROVER_YAML = REPO / "configs/vehicles/emaxx.yaml"
HELI_YAML = REPO / "configs/vehicles/maxi-joker.yaml"


def free_udp_port() -> int:
    """A UDP port on loopback that nothing listens on right now."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def make_model(kind: str, seed: int = 0):
    cfg = load_vehicle(ROVER_YAML if kind == "rover" else HELI_YAML)
    return create_model(cfg, rng=np.random.default_rng(seed))


class Gcs:
    """A pymavlink client on the other end of the vehicle's pipe."""

    def __init__(self, endpoint, sysid: int = 255, compid: int = 190) -> None:
        self.endpoint = endpoint
        self.mav = mavlink.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.mav.robust_parsing = True
        self.log: list[tuple[float, object]] = []

    def send(self, msg) -> None:
        self.endpoint.send_bytes(msg.pack(self.mav))

    def poll(self, now: float) -> list:
        out = []
        for chunk in self.endpoint.recv_bytes():
            for m in self.mav.parse_buffer(chunk) or []:
                if m.get_type() != "BAD_DATA":
                    out.append(m)
                    self.log.append((now, m))
        return out

    def of_type(self, mtype: str, since: float = -math.inf) -> list[tuple[float, object]]:
        return [(t, m) for t, m in self.log if m.get_type() == mtype and t >= since]

    def command(self, target: int, cmd: int, *params: float) -> None:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(target, 1, cmd, 0, *p))

    def override(self, target: int, channels: dict[int, int]) -> None:
        vals = [channels.get(ch, 65535 if ch <= 8 else 0) for ch in range(1, 19)]
        self.send(mavlink.MAVLink_rc_channels_override_message(target, 1, *vals))


class Rig:
    """One vehicle plus a GCS, stepped together on simulated time."""

    def __init__(self, kind: str = "rover", sysid: int = 1, gcs_sysid: int = 255,
                 dt: float = 0.01, **kw) -> None:
        self.model = make_model(kind)
        a, b = memory_pair()
        self.vehicle = SimVehicle(self.model, a, sysid=sysid, origin=ORIGIN, **kw)
        self.gcs = Gcs(b, sysid=gcs_sysid)
        self.sysid = sysid
        self.dt = dt
        self.t = 0.0
        self.vehicle.step(self.t)

    def run(self, duration: float, every=None, period: float = 0.1) -> None:
        """Advance ``duration`` s; call ``every(t)`` each ``period`` s (e.g. to send)."""
        n = int(round(duration / self.dt))
        k = max(1, int(round(period / self.dt)))
        for i in range(n):
            if every is not None and i % k == 0:
                every(self.t)
            self.t = round(self.t + self.dt, 9)
            self.vehicle.step(self.t)
            self.gcs.poll(self.t)

    def acks(self, command: int) -> list[int]:
        return [m.result for _, m in self.gcs.of_type("COMMAND_ACK") if m.command == command]

    def arm(self) -> None:
        self.gcs.command(self.sysid, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        self.run(0.05)
        assert self.vehicle.armed

    def set_mode(self, number: int) -> None:
        self.gcs.command(self.sysid, mavlink.MAV_CMD_DO_SET_MODE,
                         mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)
        self.run(0.05)


def enu_track(gcs: Gcs, since: float = -math.inf) -> tuple[np.ndarray, np.ndarray]:
    """(times, ENU positions) from the GLOBAL_POSITION_INT messages received."""
    rows = gcs.of_type("GLOBAL_POSITION_INT", since)
    times = np.array([t for t, _ in rows])
    pts = np.array([pymap3d.geodetic2enu(m.lat * 1e-7, m.lon * 1e-7, m.alt * 1e-3, *ORIGIN)
                    for _, m in rows])
    return times, pts


def speeds(gcs: Gcs, since: float = -math.inf) -> tuple[np.ndarray, np.ndarray]:
    """(times, horizontal speed m/s) from GLOBAL_POSITION_INT velocities."""
    rows = gcs.of_type("GLOBAL_POSITION_INT", since)
    return (np.array([t for t, _ in rows]),
            np.array([math.hypot(m.vx, m.vy) / 100.0 for _, m in rows]))


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """Least-squares (Kasa) circle fit: (centre, radius)."""
    x, y = xy[:, 0], xy[:, 1]
    a = np.column_stack([x, y, np.ones_like(x)])
    b = x * x + y * y
    c, *_ = np.linalg.lstsq(a, b, rcond=None)
    cx, cy = c[0] / 2, c[1] / 2
    return np.array([cx, cy]), float(math.sqrt(c[2] + cx * cx + cy * cy))


def count_by_type(gcs: Gcs, since: float, until: float) -> dict[str, int]:
    out: dict[str, int] = defaultdict(int)
    for t, m in gcs.log:
        if since <= t < until:
            out[m.get_type()] += 1
    return dict(out)


def make_sensors(kind: str, seed: int = 1, **gps_overrides):
    """The vehicle's sensor suite from its YAML, optionally with GPS fields replaced."""
    import dataclasses

    from sitl.sensors import sensor_suite

    cfg = load_vehicle(ROVER_YAML if kind == "rover" else HELI_YAML)
    sp = cfg.sensors
    if gps_overrides:
        sp = dataclasses.replace(sp, gps=dataclasses.replace(sp.gps, **gps_overrides))
    return sensor_suite(sp, np.random.default_rng(seed))


class RecordingHeli:
    """A helicopter stand-in whose truth the test sets (ground contact, a crash): it keeps the
    servo pulses it is stepped with and does not move."""

    def __init__(self) -> None:
        self.params = HeliParams()
        self.truth = Truth()
        self.pulses: list[dict[int, int]] = []

    def step(self, dt, pulses) -> None:
        self.pulses.append(dict(pulses))
