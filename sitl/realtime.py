"""Real-time runs: the radio, the simulated vehicles and the companion daemons as processes.

``sitl run --realtime SCENARIO`` (:func:`run_realtime`) and the end-to-end tests use the same
machinery, :class:`RealtimeFleet`:

* every port is a free UDP port on 127.0.0.1 chosen at run time
  (:func:`sitl.processes.free_udp_ports`);
* each vehicle entry's daemon config is rewritten into the work directory with its vehicle link,
  bus address and radio address replaced and every file it references made absolute
  (:func:`rewrite_config`);
* ``sitl radio`` forwards the field bus between the daemons and to a
  :class:`sitl.bus_monitor.BusMonitor` subscribed from the start (``--peer``); the monitor
  decodes the signed bus with the fleet key (positions, formations) and can copy every datagram
  to a tlog;
* one ``sitl vehicle`` per entry, listening on its vehicle port (``udpin``), started at the entry's
  ENU start pose (given to ``sitl vehicle`` as its geodetic ``--home``) and heading;
* one ``companion ugv|uav`` per entry, each with its own sd_notify socket
  (:class:`sitl.processes.NotifyListener`: READY, WATCHDOG, STOPPING as systemd would see them);
* :class:`sitl.bus_monitor.VehicleProbe` connects as a second client to a vehicle's port and
  reads its telemetry (armed, mode, velocity, height, RC overrides), to judge the vehicles after
  the daemons stop.

Every process is a :class:`sitl.processes.ManagedProcess` (its own session, stdout/stderr in
the work directory), and :meth:`RealtimeFleet.close` ends them all (SIGTERM, then SIGKILL after
a bounded wait). Every wait has a timeout. ``LOOPBACK``, ``ManagedProcess`` and
``free_udp_ports`` are importable from here too.
"""

from __future__ import annotations

import math
import signal
import sys
import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from companion.config.loader import load_document
from companion.link.geo import GeoFrame
from sitl.bus_monitor import BusMonitor, PositionLog, VehicleProbe, VehicleSnapshot
from sitl.processes import LOOPBACK, ManagedProcess, NotifyListener, free_udp_ports
from sitl.trace import FormationTrace, Trace, VehicleTrace

__all__ = ["LOOPBACK", "ManagedProcess", "Member", "MemberSpec", "RadioSettings", "RealtimeFleet",
           "free_udp_ports", "rewrite_config", "run_realtime", "scenario_members"]


def _absolute_refs(node: Any, base: Path, key: str | None = None) -> Any:
    """Copy of a YAML tree with file references made absolute (``{file: ...}`` includes, rule
    bases, signing key and timestamp files)."""
    if isinstance(node, dict):
        return {k: _absolute_refs(v, base, k) for k, v in node.items()}
    if isinstance(node, list | tuple):
        return [_absolute_refs(v, base, key) for v in node]
    if isinstance(node, str) and key in ("file", "key_file", "timestamp_file", "roll_pitch",
                                         "collective", "yaw"):
        path = Path(node)
        return str(path if path.is_absolute() else (base / path).resolve())
    return node


def rewrite_config(source: Path, target: Path, *, vehicle_port: int, bus_port: int,
                   radio_port: int, overrides: Mapping[str, Any] | None = None) -> Path:
    """Write ``source`` (a daemon config) to ``target`` with the vehicle link
    ``udpout:127.0.0.1:vehicle_port``, the bus bound to ``127.0.0.1:bus_port`` sending to
    ``127.0.0.1:radio_port``, and absolute file references. ``overrides`` sets values by dotted
    key first (``{"flight_plan.waypoints": [...]}``). Returns ``target``."""
    data = load_document(source).data
    for dotted, value in (overrides or {}).items():
        *parents, last = dotted.split(".")
        node = data
        for key in parents:
            node = node.setdefault(key, {})
        node[last] = value
    data = _absolute_refs(data, Path(source).resolve().parent)
    links = data.setdefault("links", {})
    links.setdefault("vehicle", {})["connection"] = f"udpout:{LOOPBACK}:{vehicle_port}"
    bus = links.setdefault("bus", {})
    bus["bind"] = f"{LOOPBACK}:{bus_port}"
    bus["send_to"] = [f"{LOOPBACK}:{radio_port}"]
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(yaml.safe_dump(data, sort_keys=False), encoding="utf-8")
    return target


# The fleet ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class MemberSpec:
    """One vehicle of a real-time run: daemon config, vehicle model file, ENU start, heading
    (degrees CCW from east, as in scenarios), and config values to override (dotted keys, see
    :func:`rewrite_config`)."""

    config: Path
    model: Path
    start: tuple[float, ...] = (0.0, 0.0, 0.0)
    heading_deg: float = 0.0
    overrides: Mapping[str, Any] = field(default_factory=dict)


@dataclass
class Member:
    """A :class:`MemberSpec` with its ports, generated config and processes."""

    spec: MemberSpec
    cfg: Any
    kind: str  # "heli" | "rover"
    vehicle_port: int
    bus_port: int
    config: Path
    notify: NotifyListener
    vehicle: ManagedProcess | None = None
    daemon: ManagedProcess | None = None
    exit_status: int | None = None

    @property
    def sysid(self) -> int:
        return int(self.cfg.vehicle.sysid)

    @property
    def role(self) -> str:
        return str(self.cfg.role)

    @property
    def daemon_kind(self) -> str:
        return str(self.cfg.kind)


@dataclass(frozen=True)
class RadioSettings:
    """Impairments of ``sitl radio`` (scenario ``radio:`` in seconds)."""

    loss: float = 0.0
    latency_s: float = 0.005
    jitter_s: float = 0.002
    p_good_to_bad: float = 0.0
    p_bad_to_good: float = 1.0
    loss_in_good: float = 0.0
    loss_in_bad: float = 1.0
    max_range_m: float = math.inf

    @classmethod
    def from_scenario(cls, radio: Any) -> RadioSettings:
        b = radio.burst
        return cls(radio.loss, radio.latency_ms / 1000.0, radio.jitter_ms / 1000.0,
                   b.p_good_to_bad, b.p_bad_to_good, b.loss_in_good, b.loss_in_bad,
                   radio.max_range_m)


def _python_module(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, *args]


class RealtimeFleet:
    """Radio, vehicles, monitor and daemons of one real-time run (see the module docstring).

    Use as a context manager: leaving it ends every process. ``physics_hz`` is each vehicle's
    physics rate; ``tap`` receives every bus datagram the monitor hears.
    """

    def __init__(self, members: Iterable[MemberSpec], workdir: Path, *,
                 radio: RadioSettings | None = None, seed: int = 1, physics_hz: float = 200.0,
                 tap: Callable[[float, bytes], None] | None = None) -> None:
        import companion.config.uav  # noqa: F401  (registers kind: uav)
        import companion.config.ugv  # noqa: F401  (registers kind: ugv)
        from companion.config import load_config
        from sitl.model_params import load_vehicle

        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.radio_settings = radio or RadioSettings()
        self.seed = int(seed)
        self.physics_hz = float(physics_hz)
        specs = list(members)
        ports = free_udp_ports(2 * len(specs) + 2)
        self.radio_port, monitor_port = ports[0], ports[1]
        self.members: list[Member] = []
        self.processes: list[ManagedProcess] = []
        sysids: set[int] = set()
        for k, spec in enumerate(specs):
            source_cfg = load_config(spec.config)
            sysid = int(source_cfg.vehicle.sysid)
            if sysid in sysids:
                raise ValueError(f"{spec.config}: system id {sysid} is used twice")
            sysids.add(sysid)
            vport, bport = ports[2 + 2 * k], ports[3 + 2 * k]
            target = rewrite_config(Path(spec.config),
                                    self.workdir / f"{source_cfg.vehicle.name}.yaml",
                                    vehicle_port=vport, bus_port=bport, radio_port=self.radio_port,
                                    overrides=spec.overrides)
            cfg = load_config(target)
            kind = load_vehicle(spec.model).model
            self.members.append(Member(spec, cfg, kind, vport, bport, target, NotifyListener()))
        if not self.members:
            raise ValueError("a real-time run needs at least one vehicle")
        first = self.members[0].cfg
        self.origin = first.field.origin
        self.geo = GeoFrame(self.origin.lat, self.origin.lon, self.origin.alt)
        self.monitor = BusMonitor(first, monitor_port, tap=tap,
                                  notify=[m.notify for m in self.members])
        self.radio: ManagedProcess | None = None
        self.started_at: float | None = None

    # ------------------------------------------------------------------ lookup
    def member(self, sysid: int) -> Member:
        for m in self.members:
            if m.sysid == sysid:
                return m
        raise KeyError(sysid)

    def by_role(self, role: str) -> list[Member]:
        return [m for m in self.members if m.role == role]

    # ------------------------------------------------------------------ starting
    def _spawn(self, name: str, argv: list[str], env: Mapping[str, str] | None = None
               ) -> ManagedProcess:
        proc = ManagedProcess(name, argv, self.workdir, env)
        self.processes.append(proc)
        return proc

    def start_radio(self, timeout: float = 15.0) -> None:
        r = self.radio_settings
        o = self.origin
        argv = _python_module(
            "sitl.cli", "radio", "--bind", f"{LOOPBACK}:{self.radio_port}",
            "--peer", f"monitor={LOOPBACK}:{self.monitor.port}",
            "--loss", repr(r.loss), "--latency", repr(r.latency_s), "--jitter", repr(r.jitter_s),
            "--p-good-to-bad", repr(r.p_good_to_bad), "--p-bad-to-good", repr(r.p_bad_to_good),
            "--loss-in-good", repr(r.loss_in_good), "--loss-in-bad", repr(r.loss_in_bad),
            "--seed", str(self.seed), "--origin", f"{o.lat!r},{o.lon!r},{o.alt!r}")
        if math.isfinite(r.max_range_m):
            argv += ["--max-range", repr(r.max_range_m)]
        self.radio = self._spawn("radio", argv)
        if not self.radio.wait_for_output(lambda s: "listening on" in s, timeout):
            raise RuntimeError(f"sitl radio did not start: {self.radio.stderr()[-2000:]}")

    def start_vehicles(self, timeout: float = 20.0) -> None:
        for m in self.members:
            start = tuple(float(v) for v in m.spec.start) + (0.0,) * (3 - len(m.spec.start))
            lat, lon, alt = self.geo.to_geodetic(*start)
            argv = _python_module(
                "sitl.cli", "vehicle", "--model", m.kind, "--sysid", str(m.sysid),
                "--mavlink", f"udpin:{LOOPBACK}:{m.vehicle_port}",
                "--home", f"{float(lat)!r},{float(lon)!r},{float(alt)!r}",
                "--heading", repr(90.0 - float(m.spec.heading_deg)),
                "--config", str(Path(m.spec.model).resolve()),
                "--rate", repr(self.physics_hz), "--seed", str(self.seed * 1000 + m.sysid))
            m.vehicle = self._spawn(f"vehicle-{m.sysid}", argv)
        for m in self.members:
            assert m.vehicle is not None
            if not m.vehicle.wait_for_output(lambda s: "sitl vehicle:" in s, timeout):
                raise RuntimeError(f"sitl vehicle {m.sysid} did not start: "
                                   f"{m.vehicle.stderr()[-2000:]}")

    def start_monitor(self) -> None:
        self.monitor.start()

    def start_daemons(self, timeout: float = 30.0) -> None:
        """Start every daemon and wait for each one's ``READY=1``."""
        for m in self.members:
            argv = _python_module("companion.cli", m.daemon_kind, "--config", str(m.config))
            m.daemon = self._spawn(f"companion-{m.daemon_kind}-{m.sysid}", argv, m.notify.env())
        self.started_at = self.monitor.now()
        end = time.monotonic() + timeout
        for m in self.members:
            assert m.daemon is not None
            while not m.notify.lines("READY=1"):
                if time.monotonic() > end or not m.daemon.alive():
                    raise RuntimeError(f"daemon {m.sysid} not ready: "
                                       f"{m.daemon.stderr()[-2000:]}{m.daemon.stdout()[-2000:]}")
                time.sleep(0.05)

    def start(self) -> RealtimeFleet:
        """Radio, monitor, vehicles, daemons, in that order."""
        self.start_radio()
        self.start_monitor()
        self.start_vehicles()
        self.start_daemons()
        return self

    # ------------------------------------------------------------------ running
    def run(self, duration: float, progress: Callable[[float], None] | None = None,
            check_every: float = 1.0) -> None:
        """Let the fleet run for ``duration`` seconds; raises if a process dies meanwhile."""
        start = time.monotonic()
        end = start + duration
        while True:
            now = time.monotonic()
            if now >= end:
                break
            dead = [p.name for p in self.processes if not p.alive()]
            if dead:
                raise RuntimeError(f"processes ended during the run: {', '.join(dead)}")
            if progress is not None:
                progress(now - start)
            time.sleep(min(check_every, end - now))

    def stop_daemons(self, members: Iterable[Member] | None = None,
                     timeout: float = 60.0) -> dict[int, int | None]:
        """SIGTERM to each daemon at once, then wait (bounded) for all of them to exit."""
        chosen = list(self.members if members is None else members)
        for m in chosen:
            if m.daemon is not None:
                m.daemon.signal(signal.SIGTERM)
        end = time.monotonic() + timeout
        for m in chosen:
            if m.daemon is not None:
                m.exit_status = m.daemon.wait(end - time.monotonic())
        return {m.sysid: m.exit_status for m in chosen}

    def probe(self, member: Member, timeout: float = 3.0) -> VehicleSnapshot:
        """The vehicle's own telemetry, read as a second client."""
        probe = VehicleProbe(member.vehicle_port, member.sysid)
        try:
            return probe.snapshot(timeout)
        finally:
            probe.close()

    def daemon_events(self, member: Member, event: str | None = None) -> list[dict[str, Any]]:
        if member.daemon is None:
            return []
        events = member.daemon.json_events()
        return events if event is None else [e for e in events if e.get("event") == event]

    # ------------------------------------------------------------------ results
    def trace(self) -> Trace:
        """What the monitor recorded, as a :class:`sitl.trace.Trace` (monitor seconds)."""
        vehicles: dict[int, VehicleTrace] = {}
        with self.monitor.lock:
            for m in self.members:
                log = self.monitor.positions.get(m.sysid, PositionLog())
                vehicles[m.sysid] = VehicleTrace(
                    sysid=m.sysid, kind=m.kind, role=m.role, times=np.asarray(log.times, float),
                    position=np.asarray(log.position, float).reshape(-1, 3),
                    velocity=np.asarray(log.velocity, float).reshape(-1, 3),
                    heading=np.asarray(log.heading, float))
            fl = self.monitor.formations
            widths = fl.widths[-1] if fl.widths else self._widths()
            formation = FormationTrace(
                times=np.asarray(fl.times, float),
                center=np.asarray(fl.center, float).reshape(-1, 2),
                heading=np.asarray(fl.heading, float), r_star=np.asarray(fl.r_star, float),
                gamma=np.asarray(fl.gamma, float),
                dr_in=widths[0], dr_out=widths[1], dr_avoid=widths[2])
        return Trace(vehicles=vehicles, formation=formation, waypoints=self._waypoints(),
                     road=self._road())

    def formation_params(self) -> Any:
        """The configured formation of the first follower (band widths for the metrics)."""
        for m in self.members:
            if m.role == "beta" and getattr(m.cfg, "formation", None) is not None:
                return m.cfg.formation.to_params()
        for m in self.members:
            if getattr(m.cfg, "formation", None) is not None:
                return m.cfg.formation.to_params()
        from companion.formation import FormationParams

        return FormationParams.table1()

    def _widths(self) -> tuple[float, float, float]:
        p = self.formation_params()
        return float(p.dr_in), float(p.dr_out), float(p.dr_avoid)

    def _waypoints(self) -> np.ndarray | None:
        for m in self.members:
            if m.role == "alpha":
                wps = m.cfg.flight_plan.waypoints
                return np.asarray([tuple(w) for w in wps], dtype=float).reshape(-1, 3)
        return None

    def _road(self) -> np.ndarray | None:
        for m in self.members:
            if m.role == "convoy" and m.cfg.convoy is not None:
                pts = [(w.x, w.y) if not w.is_geodetic else
                       tuple(self.geo.to_enu(w.lat, w.lon, self.origin.alt)[:2])
                       for w in m.cfg.convoy.waypoints]
                return np.asarray(pts, dtype=float).reshape(-1, 2)
        return None

    def summary(self) -> dict[int, dict[str, Any]]:
        """Per vehicle: kind, role, name, the daemon's exit status and its final ``stopped``
        event (safe exit), the notify messages systemd would have seen."""
        out: dict[int, dict[str, Any]] = {}
        for m in self.members:
            stopped = self.daemon_events(m, "stopped")
            out[m.sysid] = {
                "kind": m.kind, "role": m.role, "name": str(m.cfg.vehicle.name),
                "daemon_exit": m.exit_status,
                "safe_exit": stopped[-1] if stopped else None,
                "notify_ready": bool(m.notify.lines("READY=1")),
                "notify_watchdogs": len(m.notify.lines("WATCHDOG=1")),
                "notify_stopping": bool(m.notify.lines("STOPPING=1")),
            }
        return out

    # ------------------------------------------------------------------ teardown
    def close(self) -> None:
        """End every process (daemons first, so that they still reach their vehicles)."""
        ordered = [m.daemon for m in self.members if m.daemon is not None]
        ordered += [p for p in self.processes if p not in ordered]
        for proc in ordered:
            proc.stop(timeout=3.0)
        self.monitor.close()
        for m in self.members:
            m.notify.close()

    def __enter__(self) -> RealtimeFleet:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


# sitl run --realtime ------------------------------------------------------------------------------


def scenario_members(scenario: Any) -> list[MemberSpec]:
    """The vehicles of a scenario (``vehicles:``; ``swarms:`` are for lockstep runs only, and so
    are ``overrides:`` and ``sysid:`` copies: each daemon here reads its config file as it is)."""
    if scenario.swarms:
        raise ValueError(f"scenario {scenario.name}: swarms: are not supported in real time "
                         "(one process per vehicle); list the vehicles under vehicles:")
    if scenario.overrides or any(v.sysid is not None for v in scenario.vehicles):
        raise ValueError(f"scenario {scenario.name}: overrides: and vehicles with sysid: are "
                         "applied in lockstep runs only (in real time every daemon reads its "
                         "config file as it is); run without --realtime")
    return [MemberSpec(Path(v.config), Path(v.model), tuple(v.start), float(v.heading_deg))
            for v in scenario.vehicles]


def run_realtime(scenario: Any, scenario_path: Path, out: Path, duration: float, seed: int,
                 progress: Callable[[float], None] | None = None) -> dict[str, Any]:
    """Run ``scenario`` with real processes over UDP on loopback for ``duration`` wall seconds,
    stop every daemon with SIGTERM, and write ``report.json``, ``telemetry.tlog`` (the field bus
    as the monitor heard it) and the figures to ``out``. Returns the report.

    Faults (``faults:``) are not injected in real time; they are listed in the report as skipped.
    """
    from sitl import metrics, plots, report
    from sitl.tlog import TlogWriter

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    members = scenario_members(scenario)
    started = time.monotonic()
    errors: list[str] = []
    with TlogWriter(out / "telemetry.tlog", epoch_s=time.time() - time.monotonic()) as tlog:
        monotonic0 = time.monotonic()

        def tap(t: float, data: bytes) -> None:
            tlog.write(monotonic0 + t, data)

        with RealtimeFleet(members, out / "realtime",
                           radio=RadioSettings.from_scenario(scenario.radio), seed=seed,
                           physics_hz=scenario.physics_hz, tap=tap) as fleet:
            fleet.start()
            try:
                fleet.run(duration, progress)
            except RuntimeError as exc:
                errors.append(str(exc))
            stop_status = fleet.stop_daemons(timeout=180.0)
            probes = {m.sysid: fleet.probe(m).as_dict() for m in fleet.members}
            trace = fleet.trace()
            params = fleet.formation_params()
            summary = fleet.summary()
            bus = fleet.monitor.counters()
    for sysid, entry in summary.items():
        entry["after_stop"] = probes.get(sysid)
        entry["daemon_exit"] = stop_status.get(sysid)
    wall = time.monotonic() - started
    values = metrics.compute(trace, params)
    rep = report.build_report(
        scenario.name, "realtime", seed, duration, wall, values, summary,
        [e.model_dump() for e in scenario.expect],
        extra={"errors": errors, "monitor": bus, "scenario_file": str(scenario_path),
               "faults_skipped": [f.model_dump() for f in scenario.faults]},
    )
    report.write_report(out, rep)
    plots.save_all(trace, params, out)
    return rep
