"""What ``companion ugv`` and ``companion uav`` share: from ``--config`` to a safe exit.

:func:`run_daemon` is the whole life of a daemon:

1. parse the command line and load the config; a bad config prints every problem to stderr as
   ``file:line: field: message`` and exits 2 before any link is opened (the signing key and
   timestamp file are checked here too);
2. JSON logs to stdout (journald), SIGTERM/SIGINT handlers;
3. open the vehicle link (``links.vehicle.connection`` as the configured GCS id and component)
   and the field bus (:class:`~companion.link.transport.BusSocket` on ``links.bus.bind``, sending
   to ``links.bus.send_to`` under the vehicle's system id); a link that cannot be opened exits 1
   (systemd's ``Restart=on-failure`` tries again);
4. build the node, open its onboard log (:mod:`companion.daemons.onboard_log`: a rotated tlog of
   both links in ``logging.onboard.directory`` or ``$LOGS_DIRECTORY``), sd_notify ``READY=1``;
5. :func:`companion.daemons.loop.run_loop` at ``loop_rate_hz`` around ``node.step(clock.now())`` on
   :class:`companion.clock.WallClock`: a step that raises is logged (throttled) and counted, and
   the loop goes on; ``WATCHDOG=1`` after steps that returned; counters and a ``STATUS=`` line
   every :data:`COUNTERS_PERIOD_S`; an event each time the autopilot, the own position or the
   leader is lost or back (:mod:`companion.daemons.health`); a vehicle link whose transport
   failed is reopened with back-off and a listening UDP link re-pinned after silence
   (:meth:`Shell.keep_vehicle_link`, :mod:`companion.link.reconnect`), each loss and return
   one event and a ``STATUS=`` line, while the node holds the vehicle on the silence;
6. on a stop signal: ``STOPPING=1``, the daemon's safe exit (:class:`Sequence` steps at the loop
   rate, watchdog still pinged, the vehicle link still kept), links closed, exit 0.

Signing timestamps: a config with ``timestamp_file: null`` keeps them in memory, except under
systemd (``$STATE_DIRECTORY`` set), where they persist in
:func:`companion.link.signing.default_timestamp_file` as docs/deployment.md says.
"""

from __future__ import annotations

import argparse
import logging
import os
import sys
import threading
import traceback
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from companion.clock import Clock, WallClock
from companion.config import ConfigError, ConfigErrors, load
from companion.daemons.health import FloodWatch, HealthWatch, rejections
from companion.daemons.logs import EventLog, setup_logging
from companion.daemons.loop import StopSignals, run_loop, wall_time
from companion.daemons.onboard_log import open_onboard_log
from companion.daemons.sdnotify import SdNotifier
from companion.link.reconnect import LinkRecovery
from companion.link.signing import SigningError, default_timestamp_file
from companion.link.transport import BusSocket, ConnectionEndpoint, MavEndpoint
from companion.nodes.common import bus_signing

EXIT_OK = 0
EXIT_RUNTIME = 1
EXIT_CONFIG = 2

#: seconds between the periodic counter logs and STATUS= lines
COUNTERS_PERIOD_S = 10.0
#: seconds between repeated logs of the same kind of step error or overrun
THROTTLE_S = 5.0

#: MAVLink severity WARNING (lower numbers are worse)
MAV_SEVERITY_WARNING = 4

NodeFactory = Callable[[Any, MavEndpoint, MavEndpoint, Callable[[], float]], Any]


@dataclass(frozen=True)
class DaemonSpec:
    """One daemon: its ``kind:`` of config, how to build its node, and its safe exit.

    ``safe_exit(shell, node, args)`` runs after the stop signal and returns the fields of the
    final log event; ``add_arguments`` adds options to the command line.
    """

    prog: str
    kind: str
    make_node: NodeFactory
    safe_exit: Callable[[Shell, Any, argparse.Namespace], dict[str, Any]]
    add_arguments: Callable[[argparse.ArgumentParser], None] | None = None


@dataclass
class ShellCounters:
    """What the shell itself counts (the node counts the rest)."""

    steps: int = 0
    errors: int = 0
    overruns: int = 0
    max_lateness_s: float = 0.0
    last_error: str = ""
    extra: dict[str, int] = field(default_factory=dict)


def parse_args(spec: DaemonSpec, argv: list[str]) -> argparse.Namespace:
    """``--config FILE`` plus whatever the daemon adds."""
    parser = argparse.ArgumentParser(
        prog=spec.prog,
        description=f"Run the {spec.kind.upper()} companion daemon (docs/deployment.md).",
    )
    parser.add_argument("--config", required=True, metavar="FILE",
                        help=f"daemon config (kind: {spec.kind})")
    if spec.add_arguments is not None:
        spec.add_arguments(parser)
    return parser.parse_args(argv)


def load_daemon_config(path: str, kind: str, env: Mapping[str, str] | None = None) -> Any:
    """Load and check a daemon config of ``kind``; raises :class:`ConfigErrors`.

    Besides validation this refuses a config of another kind and tries the bus signing (key,
    timestamp file), so nothing fails after the links are open for a reason the file holds.
    """
    import companion.config.uav  # noqa: F401  (registers kind: uav)
    import companion.config.ugv  # noqa: F401  (registers kind: ugv)


    loaded = load(path)
    cfg = loaded.config
    if getattr(cfg, "kind", None) != kind:
        raise ConfigErrors([ConfigError(path, loaded.line_of(("kind",)), "kind",
                                        f"must be {kind!r} for this daemon "
                                        f"(got {getattr(cfg, 'kind', None)!r})")])
    cfg = with_state_timestamp(cfg, os.environ if env is None else env)
    try:
        bus_signing(cfg, wall_time)
    except (SigningError, OSError) as exc:
        raise ConfigErrors([ConfigError(path, loaded.line_of(("links", "bus", "signing")),
                                        "links.bus.signing", str(exc))]) from None
    return cfg


def with_state_timestamp(cfg: Any, env: Mapping[str, str]) -> Any:
    """``cfg`` with the signing timestamp file in systemd's state directory when the config
    leaves it ``null`` and ``$STATE_DIRECTORY`` is set; otherwise ``cfg`` unchanged."""
    signing = cfg.links.bus.signing
    if signing is None or signing.timestamp_file is not None or not env.get("STATE_DIRECTORY"):
        return cfg
    path = default_timestamp_file(cfg.vehicle.sysid, env)
    bus = cfg.links.bus.model_copy(
        update={"signing": signing.model_copy(update={"timestamp_file": path})})
    return cfg.model_copy(update={"links": cfg.links.model_copy(update={"bus": bus})})


def open_links(cfg: Any) -> tuple[MavEndpoint, MavEndpoint]:
    """The vehicle link and the field-bus socket of ``cfg``; raises ``OSError``/``ValueError``."""
    v = cfg.links.vehicle
    vehicle = ConnectionEndpoint(v.connection, int(v.gcs_sysid), int(v.component_id),
                                 autopilot_sysid=int(cfg.vehicle.sysid))
    try:
        b = cfg.links.bus
        bus = BusSocket(b.bind, b.send_to, int(cfg.vehicle.sysid), int(v.component_id))
    except (OSError, ValueError):
        vehicle.close()
        raise
    return vehicle, bus


class Shell:
    """The running daemon around one node: clock, notifier, log, stop event and counters."""

    def __init__(self, spec: DaemonSpec, cfg: Any, log: EventLog, notifier: SdNotifier,
                 clock: Clock, stop: threading.Event) -> None:
        self.spec = spec
        self.cfg = cfg
        self.log = log
        self.notifier = notifier
        self.clock = clock
        self.stop = stop
        self.rate_hz = float(cfg.loop_rate_hz)
        self.counters = ShellCounters()
        self.health = HealthWatch()
        self.floods = FloodWatch()
        self.vehicle_link = LinkRecovery(float(cfg.links.vehicle.timeout_s))
        self.node: Any = None
        self._next_report: float | None = None

    @property
    def name(self) -> str:
        return str(self.cfg.vehicle.name)

    def on_error(self, exc: BaseException) -> bool:
        """A step raised: count it, log it (throttled), keep looping."""
        self.counters.errors += 1
        self.counters.last_error = f"{type(exc).__name__}: {exc}"
        self.log.throttled(f"step_error:{type(exc).__name__}", self.clock.now(), THROTTLE_S,
                           logging.ERROR, "step_error", error=self.counters.last_error,
                           errors=self.counters.errors,
                           exception="".join(traceback.format_exception(exc)))
        return True

    def on_overrun(self, now: float, lateness: float) -> None:
        self.counters.overruns += 1
        self.counters.max_lateness_s = max(self.counters.max_lateness_s, lateness)
        self.log.throttled("overrun", now, THROTTLE_S, logging.WARNING, "overrun",
                           lateness_s=round(lateness, 4), overruns=self.counters.overruns)

    def report(self, node: Any, now: float, status: str, force: bool = False) -> None:
        """Every :data:`COUNTERS_PERIOD_S`: the counters as one log event (with the field bus's
        worst senders) and a STATUS= line."""
        if self._next_report is None:
            self._next_report = now + COUNTERS_PERIOD_S
        if not force and now < self._next_report:
            return
        self._next_report = now + COUNTERS_PERIOD_S
        c = self.counters
        node_counters = node.counters()
        sources = getattr(node.links.bus.endpoint, "sources", None)
        extra = {"bus_sources": sources.worst(5)} if sources is not None else {}
        self.log.info("counters", steps=c.steps, step_errors=c.errors, overruns=c.overruns,
                      max_lateness_s=round(c.max_lateness_s, 4), **node_counters, **extra)
        self.notifier.status(self.status_line(node, status))

    def status_line(self, node: Any, status: str) -> str:
        """``systemctl status``'s line: steps, errors, overruns, what each link rejected by
        kind, and which links are flooded."""
        c = self.counters
        parts = [f"{status}: {c.steps} steps, {c.errors} errors, {c.overruns} overruns"]
        for name, endpoint in (("bus", node.links.bus.endpoint), ("vehicle", node.links.vehicle)):
            kinds = rejections(endpoint.stats)
            if kinds:
                parts.append(f"{name} rejected {endpoint.stats.dropped()} ({kinds})")
        flooded = self.floods.flooded()
        if flooded:
            parts.append(f"FLOOD on {', '.join(flooded)}")
        link = self.vehicle_link.status(self.clock.now())
        if link is not None:
            parts.append(link)
        return "; ".join(parts)

    def keep_vehicle_link(self, node: Any, now: float) -> None:
        """Keep the vehicle link open: a transport that failed (``endpoint.failure``: a serial
        device gone, a TCP connection closed) is reopened on :attr:`vehicle_link`'s back-off,
        and a listening UDP link lets go of an autopilot address silent for the link's timeout
        so the autopilot is heard again from wherever it comes back. Each loss and return is one
        event (``vehicle_link_lost`` with the error, ``vehicle_link_reopened`` with the attempts
        and the downtime, ``vehicle_link_unpinned``, ``vehicle_link_pinned``) and a new
        ``STATUS=`` line. The node meanwhile holds the vehicle: it hears no autopilot.
        Endpoints that cannot be reopened (the simulator's in-memory links) are left alone."""
        endpoint = node.links.vehicle
        if not hasattr(endpoint, "reopen"):
            return
        link = self.vehicle_link
        where = str(getattr(endpoint, "connection", ""))
        changed = False
        if endpoint.failure is not None and link.lost(now, endpoint.failure):
            self.log.warning("vehicle_link_lost", connection=where, error=endpoint.failure)
            changed = True
        if link.reopen_due(now):
            changed = True
            try:
                endpoint.reopen()
            except (OSError, ValueError) as exc:
                link.reopen_failed(now, str(exc))
            else:
                outage = link.reopened(now)
                if outage is not None:
                    fields: dict[str, Any] = {
                        "connection": where, "attempts": outage.attempts,
                        "downtime_s": round(outage.downtime_s, 2), "error": outage.error}
                    if outage.attempts > 1:
                        fields["last_error"] = outage.last_error
                    if endpoint.library_output:
                        fields["library_output"] = endpoint.library_output
                    self.log.info("vehicle_link_reopened", **fields)
        if endpoint.listening and not link.down:
            changed |= self._keep_pin(node, endpoint, link, where, now)
        if changed:
            self.notifier.status(self.status_line(node, "running"))

    def _keep_pin(self, node: Any, endpoint: Any, link: LinkRecovery, where: str,
                  now: float) -> bool:
        """The pin of a listening UDP link: log a new one, let go of a silent one."""
        pin = link.observe_pin(now, _address(endpoint.autopilot))
        if pin is not None:
            fields: dict[str, Any] = {"connection": where, "autopilot": pin.address}
            if pin.previous is not None:
                fields["previous"] = pin.previous
            if pin.after_s is not None:
                fields["after_s"] = round(pin.after_s, 2)
            self.log.info("vehicle_link_pinned", **fields)
        silent_s = node.links.telemetry.message_age(now)
        if not link.release_due(now, silent_s):
            return pin is not None
        released = link.release(now)
        endpoint.release_pin()
        self.log.warning("vehicle_link_unpinned", connection=where, autopilot=released,
                         silent_s=round(min(silent_s, 1e9), 2))
        return True

    def watch_health(self, node: Any, now: float) -> None:
        """Log each change of the node's link health (``autopilot_lost``, ``leader_up``, ...),
        what the autopilot said (``autopilot_says``: STATUSTEXT, a warning from severity
        WARNING up), and a flood's start and end on either link (``bus_flood``,
        ``bus_flood_over``, with the worst senders on the bus)."""
        links = node.links
        for change in self.health.update(now, links.health(now)):
            fields: dict[str, Any] = {"what": change.what}
            if change.since is not None:
                fields["after_s"] = round(now - change.since, 2)
            self.log.event(logging.INFO if change.ok else logging.WARNING, change.event,
                           **fields)
        for _, severity, text in links.telemetry.take_statustexts():
            level = logging.WARNING if severity <= MAV_SEVERITY_WARNING else logging.INFO
            self.log.event(level, "autopilot_says", severity=severity, text=text)
        endpoints = {"bus": links.bus.endpoint, "vehicle": links.vehicle}
        changes = self.floods.update(now, self.counters.steps,
                                     {name: e.stats for name, e in endpoints.items()})
        for change in changes:
            fields = dict(change.fields)
            sources = getattr(endpoints[change.link], "sources", None)
            if sources is not None:
                fields["sources"] = sources.worst()
            self.log.event(logging.WARNING if change.started else logging.INFO, change.event,
                           **fields)
        if changes:
            self.notifier.status(self.status_line(node, "running"))

    def run(self, node: Any) -> Any:
        """The main loop until the stop event; returns :class:`companion.daemons.loop.LoopStats`."""
        self.node = node

        def step(now: float) -> None:
            self.counters.steps += 1
            try:
                node.step(now)
            finally:
                self.keep_vehicle_link(node, now)
                self.report(node, now, "running")
                self.watch_health(node, now)

        return run_loop(step, self.rate_hz, self.clock, self.stop, on_overrun=self.on_overrun,
                        watchdog=self.notifier, on_error=self.on_error)

    def sequence(self, step: Callable[[float], bool], budget_s: float,
                 every: Callable[[float, float], None] | None = None) -> Sequence:
        """Call ``step(now)`` at the loop rate until it returns true or ``budget_s`` passes.

        Steps that raise are counted and logged as in the main loop; the watchdog is still
        pinged, and the vehicle link of the node :meth:`run` ran is still kept open (a UAV
        landing on SIGTERM gets its serial port back). ``every(now, elapsed)`` runs before each
        step (e.g. to extend systemd's timeout).
        """
        done = threading.Event()
        seq = Sequence(budget_s=budget_s, started=self.clock.now())

        def wrapped(now: float) -> None:
            seq.elapsed_s = now - seq.started
            if seq.elapsed_s >= budget_s:
                done.set()
                return
            if every is not None:
                every(now, seq.elapsed_s)
            seq.steps += 1
            try:
                if step(now):
                    seq.completed = True
                    done.set()
            finally:
                if self.node is not None:
                    self.keep_vehicle_link(self.node, now)

        stats = run_loop(wrapped, self.rate_hz, self.clock, done, watchdog=self.notifier,
                         on_error=self.on_error)
        seq.elapsed_s = stats.stopped - seq.started
        return seq


def _address(address: Any) -> str | None:
    """``"host:port"`` of a UDP address (None stays None)."""
    if address is None:
        return None
    host, port = address
    return f"{host}:{port}"


@dataclass
class Sequence:
    """The outcome of :meth:`Shell.sequence`."""

    budget_s: float
    started: float
    steps: int = 0
    elapsed_s: float = 0.0
    completed: bool = False


def run_daemon(spec: DaemonSpec, argv: list[str] | None = None,
               clock: Clock | None = None, env: Mapping[str, str] | None = None) -> int:
    """The life of a daemon (module docstring). Returns the exit status."""
    args = parse_args(spec, list(sys.argv[1:] if argv is None else argv))
    try:
        cfg = load_daemon_config(args.config, spec.kind, env)
    except ConfigErrors as exc:
        for error in exc.errors:
            print(error, file=sys.stderr)
        print(f"{spec.prog}: refusing to start: {len(exc.errors)} problem"
              f"{'s' * (len(exc.errors) != 1)} in the config", file=sys.stderr)
        return EXIT_CONFIG
    setup_logging(cfg.logging.level)
    log = EventLog(f"companion.{spec.kind}")
    notifier = SdNotifier(env)
    clock = WallClock() if clock is None else clock
    with StopSignals() as signals:
        shell = Shell(spec, cfg, log, notifier, clock, signals.stop)
        try:
            return _run(shell, spec, cfg, args, signals, os.environ if env is None else env)
        finally:
            notifier.close()


def _run(shell: Shell, spec: DaemonSpec, cfg: Any, args: argparse.Namespace,
         signals: StopSignals, env: Mapping[str, str]) -> int:
    log, notifier = shell.log, shell.notifier
    try:
        vehicle, bus = open_links(cfg)
    except (OSError, ValueError) as exc:
        log.error("link_open_failed", error=str(exc), vehicle=cfg.links.vehicle.connection,
                  bus=cfg.links.bus.bind)
        notifier.status(f"failed: cannot open links: {exc}")
        return EXIT_RUNTIME
    onboard = None
    try:
        try:
            node = spec.make_node(cfg, vehicle, bus, wall_time)
        except (ConfigError, ValueError, OSError) as exc:
            log.error("node_failed", error=str(exc))
            notifier.status(f"failed: {exc}")
            return EXIT_CONFIG if isinstance(exc, ConfigError) else EXIT_RUNTIME
        onboard = open_onboard_log(cfg, shell.clock, wall_time, log, env)
        if onboard is not None:
            onboard.attach(node.links)
        log.info("started", sysid=int(cfg.vehicle.sysid), name=shell.name, kind=spec.kind,
                 role=str(cfg.role), rate_hz=shell.rate_hz, vehicle=cfg.links.vehicle.connection,
                 bus_bind=cfg.links.bus.bind, bus_send_to=list(cfg.links.bus.send_to),
                 signed=cfg.links.bus.signing is not None, pid=os.getpid())
        notifier.ready(status=f"running: {shell.name} {cfg.role} at {shell.rate_hz:g} Hz")
        stats = shell.run(node)
        log.info("stopping", signals=list(signals.received), iterations=stats.iterations,
                 loop_rate_hz=round(stats.rate(), 2), overruns=stats.overruns,
                 step_errors=stats.errors, watchdog_pings=stats.watchdog_pings)
        notifier.stopping(status=f"stopping: {shell.name} making the vehicle safe")
        result = spec.safe_exit(shell, node, args)
        shell.report(node, shell.clock.now(), "stopped", force=True)
        level = logging.INFO if result.get("safe", True) else logging.ERROR
        log.event(level, "stopped", **result)
        return EXIT_OK
    finally:
        if onboard is not None:
            onboard.close()
            log.info("onboard_log_closed", **onboard.counters())
        vehicle.close()
        bus.close()
