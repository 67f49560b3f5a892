"""``sitl vehicle``: simulated vehicles in real time on real MAVLink connections.

    sitl vehicle --model rover --sysid 2 --mavlink udpout:127.0.0.1:14550
    sitl vehicle --model heli --sysid 1 --mavlink udpin:0.0.0.0:14560 --home 47.39,8.54,488
    sitl vehicle --fleet vehicles.json        # many vehicles in this one process

The physics runs at a fixed step (``--rate``, 200 Hz default) and the autopilot
(:class:`sitl.autopilot.SimVehicle`) answers on the connection string (pymavlink syntax:
``udpin:``, ``udpout:``, ``tcp:``, a serial device). ``--speedup`` runs simulated time faster
than the wall clock. ``--home`` is the ENU origin (the field origin); the vehicle starts at
``--start`` (ENU metres from it, default the origin itself), facing ``--heading``. Its simulated
GPS keeps UTC from the wall clock at start (SYSTEM_TIME, as ArduPilot SITL's GPS does),
advancing with simulated time (``--speedup`` makes it run fast).

A vehicle of a real-time world (``sitl run --realtime``, :mod:`sitl.realtime`) is given the
world's seed and its index (``--world-seed``, ``--world-index``): it then draws its sensor noise,
the wind field (``--wind-*``) and the GNSS error common to the field's receivers exactly as the
lockstep world (:class:`sitl.world.World`) draws them for that seed, so every process of the
run flies in one wind and sees one common GNSS error. ``--record`` writes its true state at
``--record-hz`` (:mod:`sitl.realtime.recording`), ``--tlog`` every frame of its link
(:mod:`sitl.realtime.tlogs`). ``--fleet FILE`` hosts many vehicles in one process on one loop:
FILE is a JSON list, each item the options of one vehicle as a list of strings (the same options
as on this command line; ``--rate`` and ``--speedup`` are the loop's and come from the command
line). :class:`RealTimeRunner` is the loop.
"""

from __future__ import annotations

import argparse
import json
import math
import signal
import sys
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from companion.config.defaults import config_dir
from sitl.autopilot import MavConnectionEndpoint, SimVehicle

#: the vehicle models shipped with the package (a checkout's configs/vehicles/)
CONFIG_DIR = config_dir() / "vehicles"
DEFAULT_CONFIGS = {"rover": CONFIG_DIR / "emaxx.yaml", "heli": CONFIG_DIR / "maxi-joker.yaml",
                   "copter": CONFIG_DIR / "notional-uav.yaml"}


class RealTimeRunner:
    """Steps one or more :class:`SimVehicle` at ``rate_hz`` of simulated time, paced to the
    wall clock.

    Simulated time is ``tick / rate_hz``; tick ``k`` is due at wall time
    ``start + k / (rate_hz * speedup)``. A late loop catches up by stepping without sleeping
    (never skipping physics), and ``overruns`` counts ticks that started more than one period
    late. ``after_tick(sim_time)`` callbacks (the truth recorders) run after every tick.
    """

    def __init__(self, vehicle: SimVehicle | Sequence[SimVehicle], rate_hz: float = 200.0,
                 speedup: float = 1.0,
                 after_tick: Sequence[Callable[[float], None]] = ()) -> None:
        if rate_hz <= 0 or speedup <= 0:
            raise ValueError("rate_hz and speedup must be > 0")
        self.vehicles = [vehicle] if isinstance(vehicle, SimVehicle) else list(vehicle)
        if not self.vehicles:
            raise ValueError("no vehicle to run")
        self.vehicle = self.vehicles[0]
        self.rate_hz = float(rate_hz)
        self.speedup = float(speedup)
        self.after_tick = list(after_tick)
        self.stop_event = threading.Event()
        self.ticks = 0
        self.overruns = 0
        self._thread: threading.Thread | None = None

    @property
    def sim_time(self) -> float:
        """Simulated seconds run so far."""
        return self.ticks / self.rate_hz

    def _step(self) -> None:
        t = self.sim_time
        for vehicle in self.vehicles:
            vehicle.step(t)
        for hook in self.after_tick:
            hook(t)

    def run(self, duration: float = math.inf) -> None:
        """Run until ``duration`` simulated seconds have passed or :meth:`stop` is called."""
        period = 1.0 / (self.rate_hz * self.speedup)
        start = time.monotonic()
        self._step()
        while not self.stop_event.is_set() and self.sim_time < duration:
            self.ticks += 1
            due = start + self.ticks * period
            lag = time.monotonic() - due
            if lag < 0:
                self.stop_event.wait(-lag)
            elif lag > period:
                self.overruns += 1
            self._step()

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


def _floats(text: str, sizes: tuple[int, ...], what: str) -> tuple[float, ...]:
    try:
        vals = [float(v) for v in text.split(",")]
    except ValueError:
        vals = []
    if len(vals) not in sizes or not all(math.isfinite(v) for v in vals):
        raise argparse.ArgumentTypeError(f"expected {what}, got {text!r}")
    return tuple(vals)


def _home(text: str) -> tuple[float, float, float]:
    vals = _floats(text, (2, 3), "LAT,LON[,ALT]")
    if not (-90 <= vals[0] <= 90 and -180 <= vals[1] <= 180):
        raise argparse.ArgumentTypeError(f"latitude/longitude out of range: {text!r}")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def _enu(text: str) -> tuple[float, float, float]:
    vals = _floats(text, (2, 3), "X,Y[,Z] (ENU metres)")
    return (vals[0], vals[1], vals[2] if len(vals) == 3 else 0.0)


def _vec3(text: str) -> tuple[float, float, float]:
    x, y, z = _floats(text, (3,), "E,N,U")
    return (x, y, z)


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
                                 description="Run simulated vehicles in real time.")
    ap.add_argument("--fleet", type=Path, default=None,
                    help="JSON list of vehicles (each a list of these options) to run in this "
                         "one process; --model and --mavlink then come from the file")
    ap.add_argument("--model", choices=("heli", "rover", "copter"))
    ap.add_argument("--sysid", type=int, default=1, help="MAVLink system id (1-255)")
    ap.add_argument("--mavlink", help="pymavlink connection string, e.g. udpout:127.0.0.1:14550")
    ap.add_argument("--home", type=_home, default=(47.397742, 8.545594, 488.0),
                    help="LAT,LON[,ALT] of the ENU origin (the field origin)")
    ap.add_argument("--start", type=_enu, default=(0.0, 0.0, 0.0),
                    help="X,Y[,Z] where the vehicle starts, ENU metres from --home")
    ap.add_argument("--heading", type=float, default=0.0,
                    help="initial heading, degrees clockwise from north")
    ap.add_argument("--config", type=Path, default=None,
                    help="vehicle model YAML (default configs/vehicles/emaxx|maxi-joker|"
                         "notional-uav.yaml)")
    ap.add_argument("--rate", type=float, default=200.0, help="physics rate, Hz")
    ap.add_argument("--speedup", type=float, default=1.0,
                    help="simulated seconds per wall second")
    ap.add_argument("--duration", type=float, default=math.inf,
                    help="stop after this many simulated seconds")
    ap.add_argument("--seed", type=int, default=0, help="seed of the wind and sensor noise")
    ap.add_argument("--world-seed", type=int, default=None,
                    help="seed of the world this vehicle belongs to: sensor noise, wind field "
                         "and common GNSS error drawn as the lockstep world draws them")
    ap.add_argument("--world-index", type=int, default=0,
                    help="the vehicle's place in its world (0 first), with --world-seed")
    ap.add_argument("--wind-mean", type=_vec3, default=(0.0, 0.0, 0.0),
                    help="E,N,U mean wind of the world, m/s (with --world-seed)")
    ap.add_argument("--wind-gust", type=_vec3, default=(0.0, 0.0, 0.0),
                    help="E,N,U gust standard deviations, m/s (with --world-seed)")
    ap.add_argument("--wind-length", type=_vec3, default=(60.0, 60.0, 10.0),
                    help="E,N,U gust scale lengths, m (with --world-seed)")
    ap.add_argument("--wind-evolution", type=float, default=60.0,
                    help="time scale of the gust pattern's change, s (with --world-seed)")
    ap.add_argument("--perfect-sensors", action="store_true",
                    help="report the true state instead of the sensor models' readings")
    ap.add_argument("--param", type=_param, action="append", default=[],
                    help="autopilot parameter NAME=VALUE (repeatable)")
    ap.add_argument("--record", type=Path, default=None,
                    help="write the true state to this file (JSON lines, sitl.realtime."
                         "recording)")
    ap.add_argument("--record-hz", type=float, default=10.0, help="samples per simulated s")
    ap.add_argument("--tlog", type=Path, default=None,
                    help="write every frame of the link, both ways, to this tlog")
    return ap


@dataclass
class World:
    """What the vehicles of one process share: the wind field and the common GNSS error, and
    the generator their sensor noise is spawned from (None: each vehicle has its own)."""

    wind: Any = None
    gnss_common: Any = None
    sensors: np.random.Generator | None = None
    spawned: int = 0

    def sensor_rng(self, index: int) -> np.random.Generator:
        """The ``index``-th vehicle's sensor generator, as :class:`sitl.world.World` spawns
        them (one per vehicle, in scenario order, from its vehicle generator)."""
        assert self.sensors is not None
        if index < self.spawned:
            raise ValueError(f"--world-index {index} after {self.spawned}: list the vehicles "
                             "of one process in world order")
        children = self.sensors.spawn(index + 1 - self.spawned)
        self.spawned = index + 1
        return children[-1]


def make_world(args: argparse.Namespace) -> World:
    """The world of ``--world-seed``: the lockstep world's generators for that seed
    (:class:`sitl.world.World` spawns radio, vehicle, wind and GNSS generators in that order
    from ``default_rng(seed)``), its wind field and common GNSS error."""
    if args.world_seed is None:
        return World()
    from sitl.gnss import CommonError
    from sitl.vehicle_params import WindParams
    from sitl.wind import WindField

    _, vehicles, wind_rng, gnss_rng = np.random.default_rng(args.world_seed).spawn(4)
    wind = WindField(WindParams(args.wind_mean, args.wind_gust, args.wind_length,
                                args.wind_evolution), wind_rng)
    return World(wind=wind, gnss_common=CommonError(gnss_rng), sensors=vehicles)


def _require_link(args: argparse.Namespace) -> None:
    if args.model is None or args.mavlink is None:
        raise ValueError("--model and --mavlink are required (or --fleet)")


def make_endpoint(args: argparse.Namespace) -> Any:
    """The vehicle's link (``--mavlink``), copying its frames to ``--tlog`` if given."""
    _require_link(args)
    endpoint: Any = MavConnectionEndpoint(args.mavlink, source_system=args.sysid)
    if args.tlog is not None:
        from sitl.realtime.tlogs import TappedEndpoint
        from sitl.tlog import TlogWriter

        endpoint = TappedEndpoint(endpoint, TlogWriter(args.tlog, epoch_s=0.0))
    return endpoint


def make_vehicle(args: argparse.Namespace, world: World | None = None) -> SimVehicle:
    """Build the model, its endpoint (:func:`make_endpoint`) and the SimVehicle the arguments
    describe."""
    from sitl.model_params import create_model, load_vehicle
    from sitl.sensors import sensor_suite

    _require_link(args)
    world = world if world is not None else make_world(args)
    config = load_vehicle(args.config or DEFAULT_CONFIGS[args.model])
    if config.model != args.model:
        raise ValueError(f"{config.source} describes a {config.model}, not a {args.model}")
    heading = math.pi / 2.0 - math.radians(args.heading)
    if world.sensors is not None:
        rng_model, rng_sensors = None, world.sensor_rng(args.world_index)
    else:
        rng_model, rng_sensors = np.random.default_rng(args.seed).spawn(2)
    model = create_model(config, position=args.start, heading=heading, rng=rng_model,
                         wind=world.wind)
    sensors = None if args.perfect_sensors else sensor_suite(config.sensors, rng_sensors,
                                                             world.gnss_common)
    endpoint = make_endpoint(args)
    return SimVehicle(model, endpoint, sysid=args.sysid, origin=args.home, kind=args.model,
                      sensors=sensors, params=dict(args.param), physics_dt=1.0 / args.rate,
                      gps_epoch_s=time.time())


@dataclass
class Hosted:
    """The vehicles of one process, their recorders and what to close at the end."""

    vehicles: list[SimVehicle] = field(default_factory=list)
    recorders: list[Any] = field(default_factory=list)
    names: list[str] = field(default_factory=list)

    def close(self) -> None:
        for recorder in self.recorders:
            recorder.close()
        for vehicle in self.vehicles:
            endpoint = vehicle.endpoint
            tlog = getattr(endpoint, "tlog", None)
            if tlog is not None:
                tlog.close()
            close = getattr(endpoint, "close", None)
            if close is not None:
                close()


def _entries(args: argparse.Namespace, parser: argparse.ArgumentParser
             ) -> list[argparse.Namespace]:
    """The vehicles the command line names: itself, or each item of ``--fleet``."""
    if args.fleet is None:
        return [args]
    try:
        items = json.loads(args.fleet.read_text(encoding="utf-8"))
    except (OSError, json.JSONDecodeError) as exc:
        raise ValueError(f"{args.fleet}: {exc}") from None
    if not isinstance(items, list) or not items or not all(
            isinstance(i, list) and all(isinstance(a, str) for a in i) for i in items):
        raise ValueError(f"{args.fleet}: expected a non-empty JSON list of option lists")
    out = []
    for k, item in enumerate(items):
        try:
            entry = parser.parse_args(item)
        except SystemExit:
            raise ValueError(f"{args.fleet}: item {k}: bad options {item}") from None
        entry.rate, entry.speedup = args.rate, args.speedup
        out.append(entry)
    return out


def host(entries: list[argparse.Namespace]) -> Hosted:
    """Build every vehicle of ``entries`` (those sharing a world seed share its wind and
    common GNSS error) and their recorders."""
    from sitl.realtime.recording import TruthRecorder

    hosted = Hosted()
    worlds: dict[int | None, World] = {}
    try:
        for entry in entries:
            if not 1 <= entry.sysid <= 255:
                raise ValueError("--sysid must be 1..255")
            if entry.world_seed not in worlds or entry.world_seed is None:
                worlds[entry.world_seed] = make_world(entry)
            vehicle = make_vehicle(entry, worlds[entry.world_seed])
            hosted.vehicles.append(vehicle)
            hosted.names.append(f"{entry.model} sysid {entry.sysid} on {entry.mavlink}")
            if entry.record is not None:
                hosted.recorders.append(TruthRecorder(vehicle, entry.record, entry.record_hz))
    except BaseException:
        hosted.close()
        raise
    return hosted


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``sitl vehicle``."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        hosted = host(_entries(args, parser))
        runner = RealTimeRunner(hosted.vehicles, args.rate, args.speedup,
                                [r.sample for r in hosted.recorders])
    except (ValueError, OSError) as exc:
        print(f"sitl vehicle: {exc}", file=sys.stderr)
        return 2
    if threading.current_thread() is threading.main_thread():
        # SIGTERM (how a real-time run ends its processes) and a first SIGINT (Ctrl-C) end the
        # loop between two steps, so the records and tlogs are closed whole; a KeyboardInterrupt
        # raised inside a step or a close could leave a lock or a queue half done (a restarted
        # vehicle then hung at exit). A second SIGINT interrupts at once.
        def stop(signum: int, _frame: object) -> None:
            if signum == signal.SIGINT and runner.stop_event.is_set():
                raise KeyboardInterrupt
            runner.stop_event.set()

        signal.signal(signal.SIGTERM, stop)
        signal.signal(signal.SIGINT, stop)
    for name in hosted.names:
        print(f"sitl vehicle: {name}", flush=True)
    try:
        runner.run(args.duration)
    except KeyboardInterrupt:
        pass
    finally:
        hosted.close()
    stats = {v.sysid: v.stats for v in hosted.vehicles}
    shown = stats[runner.vehicle.sysid] if len(stats) == 1 else stats
    print(f"sitl vehicle: ran {runner.sim_time:.1f} s simulated, {runner.overruns} overruns, "
          f"stats {shown}", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
