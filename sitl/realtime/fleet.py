"""The processes of one real-time run, started, watched and ended: :class:`RealtimeFleet`.

* every port is a free UDP port on 127.0.0.1 chosen at run time
  (:func:`sitl.realtime.processes.free_udp_ports`);
* each member's daemon config (and, for a scenario, its vehicle model) is written into the work
  directory with its links on loopback (:mod:`sitl.realtime.configs`);
* ``sitl radio`` forwards the field bus between the daemons and to a
  :class:`sitl.realtime.bus_monitor.BusMonitor`; every daemon's bus port and the monitor are
  subscribed from the start (``--peer``, the daemons under their system ids, so the radio's
  per-link counters name the vehicles);
* ``sitl vehicle`` processes serve the vehicles, each listening on its vehicle port
  (``udpin``, where a ground station may join too) at its ENU start pose in the field frame;
  a scenario's swarm shares one process (``--fleet``). In a world (:class:`WorldSettings`)
  each vehicle also records its truth and its link's tlog (:mod:`sitl.realtime.recording`,
  :mod:`sitl.realtime.tlogs`), and each daemon logs its own position estimate and hover
  target (:mod:`sitl.realtime.observed`);
* one ``companion ugv|uav`` per member, each with its own sd_notify socket
  (:class:`sitl.realtime.processes.NotifyListener`: READY, WATCHDOG, STOPPING as systemd
  would see them);
* :class:`sitl.realtime.bus_monitor.VehicleProbe` connects as a second client to a vehicle's
  port and reads its telemetry, to judge the vehicles after the daemons stop.

Every process is a :class:`sitl.realtime.processes.ManagedProcess`, and
:meth:`RealtimeFleet.close` ends them all (SIGTERM, then SIGKILL after a bounded wait). Every
wait has a timeout.
"""

from __future__ import annotations

import math
import signal
import time
from collections.abc import Callable, Iterable, Mapping
from pathlib import Path
from typing import Any

from companion.link.geo import GeoFrame
from sitl.realtime import commands
from sitl.realtime.bus_monitor import BusMonitor, VehicleProbe, VehicleSnapshot
from sitl.realtime.configs import rewrite_config, write_config, write_model
from sitl.realtime.members import Member, MemberSpec, RadioSettings, WorldSettings
from sitl.realtime.processes import ManagedProcess, NotifyListener, free_udp_ports

__all__ = ["RealtimeFleet"]

#: the radio's peer id of the bus monitor
MONITOR_PEER = "monitor"


class RealtimeFleet:
    """Radio, vehicles, monitor and daemons of one real-time run (see the module docstring).

    Use as a context manager: leaving it ends every process. ``physics_hz`` is each vehicle's
    physics rate; ``tap`` receives every bus datagram the monitor hears; ``world`` makes the
    vehicles one world with the lockstep world's draws, recording their truth and tlogs.
    """

    def __init__(self, members: Iterable[MemberSpec], workdir: Path, *,
                 radio: RadioSettings | None = None, seed: int = 1, physics_hz: float = 200.0,
                 tap: Callable[[float, bytes], None] | None = None,
                 world: WorldSettings | None = None) -> None:
        import companion.config.uav  # noqa: F401  (registers kind: uav)
        import companion.config.ugv  # noqa: F401  (registers kind: ugv)

        self.workdir = Path(workdir)
        self.workdir.mkdir(parents=True, exist_ok=True)
        self.radio_settings = radio or RadioSettings()
        self.seed = int(seed)
        self.physics_hz = float(physics_hz)
        self.world = world
        #: the daemons' onboard logs in a scenario run (docs/onboard-logs.md)
        self.onboard_dir = self.workdir / "onboard"
        specs = list(members)
        if not specs:
            raise ValueError("a real-time run needs at least one vehicle")
        ports = free_udp_ports(2 * len(specs) + 2)
        self.radio_port, monitor_port = ports[0], ports[1]
        self.members: list[Member] = []
        self.processes: list[ManagedProcess] = []
        sysids: set[int] = set()
        for k, spec in enumerate(specs):
            member = self._member(spec, ports[2 + 2 * k], ports[3 + 2 * k])
            if member.sysid in sysids:
                raise ValueError(f"{spec.config}: system id {member.sysid} is used twice")
            sysids.add(member.sysid)
            self.members.append(member)
        first = self.members[0].cfg
        self.origin = first.field.origin
        self.geo = GeoFrame(self.origin.lat, self.origin.lon, self.origin.alt)
        self.monitor = BusMonitor(first, monitor_port, tap=tap,
                                  notify=[m.notify for m in self.members])
        self.radio: ManagedProcess | None = None
        self.radio_stats = self.workdir / "radio-stats.json"
        self.started_at: float | None = None
        self.ready_at: float | None = None

    def _member(self, spec: MemberSpec, vport: int, bport: int) -> Member:
        from companion.config import load_config
        from sitl.model_params import load_vehicle

        source = spec.resolved if spec.resolved is not None else load_config(spec.config)
        name = str(source.vehicle.name)
        target = self.workdir / f"{name}.yaml"
        links = {"vehicle_port": vport, "bus_port": bport, "radio_port": self.radio_port}
        if spec.resolved is not None:
            write_config(spec.resolved, target, **links,
                         onboard_dir=self.onboard_dir if self.world is not None else None)
        else:
            rewrite_config(Path(spec.config), target, overrides=spec.overrides, **links)
        if spec.resolved_model is not None:
            model_path = write_model(spec.resolved_model, self.workdir / f"{name}-model.yaml")
            kind = str(spec.resolved_model.model)
        else:
            model_path = Path(spec.model)
            kind = str(load_vehicle(spec.model).model)
        member = Member(spec, load_config(target), kind, vport, bport, target, model_path,
                        NotifyListener())
        if self.world is not None:
            member.record = self.workdir / f"vehicle-{member.sysid}.truth.jsonl"
            if self.world.tlogs:
                member.tlog = self.workdir / f"vehicle-{member.sysid}.tlog"
            member.observe = self.workdir / f"companion-{member.sysid}.observed.jsonl"
        return member

    # ------------------------------------------------------------------ lookup
    def member(self, sysid: int) -> Member:
        for m in self.members:
            if m.sysid == sysid:
                return m
        raise KeyError(sysid)

    def by_role(self, role: str) -> list[Member]:
        return [m for m in self.members if m.role == role]

    def ground_station_ports(self) -> dict[int, int]:
        """The UDP port on 127.0.0.1 of each vehicle, where a ground station may join
        (``mavproxy.py --master udpout:127.0.0.1:PORT``): each answers every client."""
        return {m.sysid: m.vehicle_port for m in self.members}

    # ------------------------------------------------------------------ starting
    def _spawn(self, name: str, argv: list[str], env: Mapping[str, str] | None = None
               ) -> ManagedProcess:
        proc = ManagedProcess(name, argv, self.workdir, env)
        self.processes.append(proc)
        return proc

    def start_radio(self, timeout: float = 15.0) -> None:
        peers = {MONITOR_PEER: self.monitor.port}
        peers.update({str(m.sysid): m.bus_port for m in self.members})
        argv = commands.radio_argv(self.radio_settings, self.radio_port, peers, self.seed,
                                   self.origin, self.radio_stats)
        self.radio = self._spawn("radio", argv)
        if not self.radio.wait_for_output(lambda s: "listening on" in s, timeout):
            raise RuntimeError(f"sitl radio did not start: {self.radio.stderr()[-2000:]}")

    def _hosts(self) -> dict[str, list[Member]]:
        hosts: dict[str, list[Member]] = {}
        for m in self.members:
            hosts.setdefault(m.spec.host or f"vehicle-{m.sysid}", []).append(m)
        return hosts

    def start_vehicles(self, timeout: float = 20.0) -> None:
        """One ``sitl vehicle`` per member, or per ``host`` for members that share one; waits
        until each has announced every vehicle it serves."""
        started = []
        for name, group in self._hosts().items():
            options = [commands.vehicle_options(m, self.origin, self.physics_hz, self.seed,
                                                self.world) for m in group]
            if len(group) == 1 and group[0].spec.host is None:
                argv = commands.vehicle_argv(options[0])
            else:
                argv = commands.vehicle_fleet_argv(options, self.workdir / f"{name}.json",
                                                   self.physics_hz)
            proc = self._spawn(name, argv)
            for m in group:
                m.vehicle = proc
            started.append((proc, len(group)))
        for proc, count in started:
            if not proc.wait_for_output(lambda s, n=count: s.count("sitl vehicle:") >= n,
                                        timeout):
                raise RuntimeError(f"{proc.name} did not start: {proc.stderr()[-2000:]}")

    def start_monitor(self) -> None:
        self.monitor.start()

    def start_daemons(self, timeout: float = 30.0) -> None:
        """Start every daemon and wait for each one's ``READY=1`` (:attr:`ready_at`: the
        monitor time when the last one was ready)."""
        for m in self.members:
            m.daemon = self._spawn(f"companion-{m.daemon_kind}-{m.sysid}", commands.daemon_argv(m),
                                   m.notify.env())
        self.started_at = self.monitor.now()
        end = time.monotonic() + timeout + 0.5 * len(self.members)
        for m in self.members:
            assert m.daemon is not None
            while not m.notify.lines("READY=1"):
                if time.monotonic() > end or not m.daemon.alive():
                    raise RuntimeError(f"daemon {m.sysid} not ready: "
                                       f"{m.daemon.stderr()[-2000:]}{m.daemon.stdout()[-2000:]}")
                time.sleep(0.05)
        self.ready_at = max(m.notify.lines("READY=1")[0][0] for m in self.members)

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

    def kill_daemons(self, timeout: float = 10.0) -> dict[int, int | None]:
        """SIGKILL to every daemon (no safe exit), then wait (bounded) for each."""
        for m in self.members:
            if m.daemon is not None:
                m.daemon.signal(signal.SIGKILL)
        for m in self.members:
            if m.daemon is not None:
                m.exit_status = m.daemon.wait(timeout)
        return {m.sysid: m.exit_status for m in self.members}

    def stop_world(self, timeout: float = 10.0) -> None:
        """End the radio (SIGTERM: it writes its counters) and the vehicles (SIGTERM: they close
        their records and tlogs), waiting for each (bounded)."""
        if self.radio is not None:
            self.radio.signal(signal.SIGTERM)
        hosts = {id(m.vehicle): m.vehicle for m in self.members if m.vehicle is not None}
        for proc in hosts.values():
            proc.signal(signal.SIGTERM)
        for proc in [self.radio, *hosts.values()]:
            if proc is not None:
                proc.wait(timeout)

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
    def trace(self, convoy_clearance_m: float | None = None, until: float = math.inf) -> Any:
        """What the run recorded, as a :class:`sitl.trace.Trace` (:mod:`sitl.realtime.traces`)."""
        from sitl.realtime.traces import fleet_trace

        return fleet_trace(self, convoy_clearance_m, until)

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
