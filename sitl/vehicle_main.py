"""``sitl vehicle``: one simulated vehicle in real time on a real MAVLink connection.

    sitl vehicle --model rover --sysid 2 --mavlink udpout:127.0.0.1:14550
    sitl vehicle --model heli --sysid 1 --mavlink udpin:0.0.0.0:14560 --home 47.39,8.54,488

The physics runs at a fixed step (``--rate``, 200 Hz default) and the autopilot
(:class:`sitl.autopilot.SimVehicle`) answers on the connection string (pymavlink syntax:
``udpin:``, ``udpout:``, ``tcp:``, a serial device). ``--speedup`` runs simulated time faster
than the wall clock. The vehicle starts at ``--home`` (the ENU origin), facing ``--heading``.
Its simulated GPS keeps UTC from the wall clock at start (SYSTEM_TIME, as ArduPilot SITL's GPS
does), advancing with simulated time (``--speedup`` makes it run fast).
:class:`RealTimeRunner` is the loop, reusable by the real-time world (one thread per vehicle).
"""

from __future__ import annotations

import argparse
import math
import sys
import threading
import time
from pathlib import Path

import numpy as np

from companion.config.defaults import config_dir
from sitl.autopilot import MavConnectionEndpoint, SimVehicle

#: the vehicle models shipped with the package (a checkout's configs/vehicles/)
CONFIG_DIR = config_dir() / "vehicles"
DEFAULT_CONFIGS = {"rover": CONFIG_DIR / "emaxx.yaml", "heli": CONFIG_DIR / "maxi-joker.yaml"}


class RealTimeRunner:
    """Steps a :class:`SimVehicle` at ``rate_hz`` of simulated time, paced to the wall clock.

    Simulated time is ``tick / rate_hz``; tick ``k`` is due at wall time
    ``start + k / (rate_hz * speedup)``. A late loop catches up by stepping without sleeping
    (never skipping physics), and ``overruns`` counts ticks that started more than one period
    late.
    """

    def __init__(self, vehicle: SimVehicle, rate_hz: float = 200.0, speedup: float = 1.0):
        if rate_hz <= 0 or speedup <= 0:
            raise ValueError("rate_hz and speedup must be > 0")
        self.vehicle = vehicle
        self.rate_hz = float(rate_hz)
        self.speedup = float(speedup)
        self.stop_event = threading.Event()
        self.ticks = 0
        self.overruns = 0
        self._thread: threading.Thread | None = None

    @property
    def sim_time(self) -> float:
        """Simulated seconds run so far."""
        return self.ticks / self.rate_hz

    def run(self, duration: float = math.inf) -> None:
        """Run until ``duration`` simulated seconds have passed or :meth:`stop` is called."""
        period = 1.0 / (self.rate_hz * self.speedup)
        start = time.monotonic()
        self.vehicle.step(self.sim_time)
        while not self.stop_event.is_set() and self.sim_time < duration:
            self.ticks += 1
            due = start + self.ticks * period
            lag = time.monotonic() - due
            if lag < 0:
                self.stop_event.wait(-lag)
            elif lag > period:
                self.overruns += 1
            self.vehicle.step(self.sim_time)

    def start(self, duration: float = math.inf) -> RealTimeRunner:
        """Run in a daemon thread."""
        self._thread = threading.Thread(target=self.run, args=(duration,), daemon=True,
                                        name=f"vehicle-{self.vehicle.sysid}")
        self._thread.start()
        return self

    def stop(self) -> None:
        """Ask the loop to end and wait for its thread."""
        self.stop_event.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)


def _home(text: str) -> tuple[float, float, float]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in (2, 3) or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected LAT,LON[,ALT], got {text!r}")
    if not (-90 <= vals[0] <= 90 and -180 <= vals[1] <= 180):
        raise argparse.ArgumentTypeError(f"latitude/longitude out of range: {text!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def _param(text: str) -> tuple[str, float]:
    name, sep, value = text.partition("=")
    try:
        number = float(value)
    except ValueError:
        number = math.nan
    if not sep or not name.strip() or not math.isfinite(number):
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    return name.strip(), number


def build_parser() -> argparse.ArgumentParser:
    """The ``sitl vehicle`` command line."""
    ap = argparse.ArgumentParser(prog="sitl vehicle",
                                 description="Run one simulated vehicle in real time.")
    ap.add_argument("--model", choices=("heli", "rover"), required=True)
    ap.add_argument("--sysid", type=int, default=1, help="MAVLink system id (1-255)")
    ap.add_argument("--mavlink", required=True,
                    help="pymavlink connection string, e.g. udpout:127.0.0.1:14550")
    ap.add_argument("--home", type=_home, default=(47.397742, 8.545594, 488.0),
                    help="LAT,LON[,ALT] where the vehicle starts (the ENU origin)")
    ap.add_argument("--heading", type=float, default=0.0,
                    help="initial heading, degrees clockwise from north")
    ap.add_argument("--config", type=Path, default=None,
                    help="vehicle model YAML (default configs/vehicles/emaxx|maxi-joker.yaml)")
    ap.add_argument("--rate", type=float, default=200.0, help="physics rate, Hz")
    ap.add_argument("--speedup", type=float, default=1.0,
                    help="simulated seconds per wall second")
    ap.add_argument("--duration", type=float, default=math.inf,
                    help="stop after this many simulated seconds")
    ap.add_argument("--seed", type=int, default=0, help="seed of the wind and sensor noise")
    ap.add_argument("--perfect-sensors", action="store_true",
                    help="report the true state instead of the sensor models' readings")
    ap.add_argument("--param", type=_param, action="append", default=[],
                    help="autopilot parameter NAME=VALUE (repeatable)")
    return ap


def make_vehicle(args: argparse.Namespace) -> SimVehicle:
    """Build the model, its endpoint and the SimVehicle the arguments describe."""
    from sitl.model_params import create_model, load_vehicle
    from sitl.sensors import sensor_suite

    config = load_vehicle(args.config or DEFAULT_CONFIGS[args.model])
    if config.model != args.model:
        raise ValueError(f"{config.source} describes a {config.model}, not a {args.model}")
    rng_model, rng_sensors = np.random.default_rng(args.seed).spawn(2)
    heading = math.pi / 2.0 - math.radians(args.heading)
    model = create_model(config, position=(0.0, 0.0, 0.0), heading=heading, rng=rng_model)
    sensors = None if args.perfect_sensors else sensor_suite(config.sensors, rng_sensors)
    endpoint = MavConnectionEndpoint(args.mavlink, source_system=args.sysid)
    return SimVehicle(model, endpoint, sysid=args.sysid, origin=args.home, kind=args.model,
                      sensors=sensors, params=dict(args.param), physics_dt=1.0 / args.rate,
                      gps_epoch_s=time.time())


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sitl vehicle``."""
    args = build_parser().parse_args(argv)
    if not 1 <= args.sysid <= 255:
        print("sitl vehicle: --sysid must be 1..255", file=sys.stderr)
        return 2
    try:
        vehicle = make_vehicle(args)
        runner = RealTimeRunner(vehicle, args.rate, args.speedup)
    except (ValueError, OSError) as exc:
        print(f"sitl vehicle: {exc}", file=sys.stderr)
        return 2
    print(f"sitl vehicle: {args.model} sysid {args.sysid} on {args.mavlink}", flush=True)
    try:
        runner.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        close = getattr(vehicle.endpoint, "close", None)
        if close is not None:
            close()
    print(f"sitl vehicle: ran {runner.sim_time:.1f} s simulated, {runner.overruns} overruns, "
          f"stats {vehicle.stats}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
