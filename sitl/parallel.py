"""The lockstep world on several cores: units in worker processes, the radio in the parent.

In a tick of :class:`sitl.world.World` the vehicles and companions of different units meet only
on the field bus, and what a companion broadcasts at tick ``k`` reaches the others at tick
``k + 1`` at the earliest (the radio delivers at the start of a tick). So the units can step in
parallel, one tick at a time, with the radio between them:

* the world is built once, in the parent, and the worker processes are forked from it: each
  starts with the identical state and keeps a share of the units (balanced by
  :data:`UNIT_COST`), its own fault schedule for them, and their recorders; the parent steps
  the first share itself;
* each tick the parent takes the radio's due datagrams and sends each worker the ones for its
  units; the worker (and meanwhile the parent, for its share) delivers them and steps its
  companions exactly as ``World.tick`` does, and answers with its vehicles' positions, the
  field-bus datagrams its companions sent (in order) and, when the world has a tap, every frame
  tapped on its links;
* a unit's vehicles need nothing from the bus, only their own companion's commands: so right
  after answering, each process advances its clock, starts and ends its faults and steps its
  vehicles to the next tick (as ``World.tick`` does before the companions), while the parent
  is still merging the answers into the radio; the last tick of a ``run`` does not step ahead,
  so between runs every process stands at the same instant;
* the parent replays the datagrams into its radio unit by unit in the world's vehicle order
  with the positions held, and the tapped frames in the order a single process taps them
  (all vehicles' frames, then all companions'), so the radio draws its random numbers in the
  same order: a run gives the same trace, tlog, radio counters and vehicle results as
  ``World.run`` for the same scenario and seed (tests/world checks this).

Forking needs a POSIX system; ``workers=1`` steps everything in the parent. Faults act where
their unit steps (each worker applies the ones of its units; the parent runs the whole schedule,
for its share and its log).

A tick's work is well under a millisecond, and on a virtual machine waking a process blocked on
its pipe costs a good part of that: while there are no more processes than cores, each side
waits for the other's message spinning on ``poll`` (for at most :data:`SPIN_S`, then blocking).
With both, the field experiment's 4 vehicles run 1.3-1.4x faster in two processes than in one
(docs/performance.md).
"""

from __future__ import annotations

import multiprocessing
import os
import threading
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import Connection
from typing import Any

from sitl.world import Recorder, World, first_formation

Frames = list[tuple[float, bytes]]


#: vehicles per worker process that ``workers=None`` ("auto") asks for: a second process pays
#: from a few vehicles on (the field experiment's 4 run 1.3-1.4x faster in two, the convoy's 43
#: about 1.6-1.8x on this 2-core machine), but its spinning wants a free core, so "auto" adds one
#: only for larger worlds, where the gain survives a loaded machine
VEHICLES_PER_WORKER = 8


#: how long a process waiting for its peer's message spins before it blocks (s): longer than a
#: tick's work, short enough that an idle parallel world does not keep a core busy
SPIN_S = 0.005


def _wait(conn: Connection, spin: bool) -> None:
    """Return once ``conn`` has a message: spinning first when ``spin``, then blocking."""
    if spin:
        deadline = time.perf_counter() + SPIN_S
        while not conn.poll():
            if time.perf_counter() > deadline:
                break
        else:
            return
    conn.poll(None)


def default_workers(world: World) -> int:
    """Processes for ``world``: one per :data:`VEHICLES_PER_WORKER` vehicles, at most one per
    core, at least one."""
    return max(1, min(os.cpu_count() or 1, len(world.units) // VEHICLES_PER_WORKER))


#: CPU per simulated second of a unit (vehicle and companion), relative to a rover's, as
#: measured on the field experiment and the convoy (docs/performance.md): a fuzzy-controlled
#: heli's 200 Hz rotor model and 50 Hz companion cost about twice a truck's.
UNIT_COST = {"heli": 2.2, "rover": 1.0, "copter": 0.6}


def partition(world: World, workers: int) -> list[list[int]]:
    """Unit sysids per worker, balanced by :data:`UNIT_COST`: costliest first onto the least
    loaded worker; each share in the world's vehicle order."""
    cost = {s: UNIT_COST.get(u.kind, 1.0) for s, u in world.units.items()}
    shares: list[list[int]] = [[] for _ in range(workers)]
    loads = [0.0] * workers
    for sysid in sorted(cost, key=lambda s: -cost[s]):
        k = loads.index(min(loads))
        shares[k].append(sysid)
        loads[k] += cost[sysid]
    order = list(world.units)
    return [sorted(share, key=order.index) for share in shares if share]


class _Outbox:
    """A share's stand-in for the radio: collects what its companions send, in order."""

    def __init__(self) -> None:
        self.sent: list[tuple[int, bytes]] = []

    def send(self, src: int, datagram: bytes, now: float) -> int:
        self.sent.append((src, bytes(datagram)))
        return 0

    def hold_positions(self, hold: bool = True) -> None:
        """Positions are held in the parent's radio."""


class _Share:
    """Some units of a world, stepped one tick at a time as ``World.tick`` steps them, with what
    their companions send on the field bus (and what their links tap) collected instead of handed
    to the radio: :meth:`advance` (clock, faults, vehicles), then :meth:`tick` (bus, companions,
    recording)."""

    def __init__(self, world: World, mine: list[int], tapping: bool) -> None:
        self.world = world
        self.units = [world.units[s] for s in mine]
        self.outbox = _Outbox()
        self.taps: dict[int, Frames] = {s: [] for s in mine}
        for unit in self.units:
            frames = self.taps[unit.sysid] if tapping else None
            if frames is not None:
                unit.sim.endpoint.tap = _collector(frames)
            unit.bus.deliver = _sender(world, unit.sysid, self.outbox, frames)
        #: the instant the vehicles were stepped to, with their positions and tapped frames,
        #: until the tick of that instant takes them (None: not stepped ahead)
        self._ahead: tuple[float, dict[int, Any], dict[int, Frames]] | None = None

    @property
    def stepped_to(self) -> float | None:
        """The instant the vehicles stand at ahead of their tick (None: not stepped ahead)."""
        return None if self._ahead is None else self._ahead[0]

    def advance(self) -> float:
        """The next tick's first half: the clock, the faults of this process's units, the
        vehicles. Returns the new simulated time."""
        world, units = self.world, self.units
        now = world.clock.advance(world.dt)
        world.faults.update(now)
        world.step_vehicles(now, units)
        positions = {u.sysid: tuple(u.sim.truth.position.tolist()) for u in units}
        self._ahead = (now, positions, _drain(self.taps))
        return now

    def tick(self, now: float, datagrams: list[tuple[int, bytes]]) -> tuple[Any, ...]:
        """The tick at ``now``, its vehicles stepped (:meth:`advance`, done here if not yet):
        deliver, step the companions, record. Returns ``(positions, sent, vehicle_taps,
        node_taps, formations or None)``."""
        if self._ahead is None:
            self.advance()
        assert self._ahead is not None
        at, positions, vehicle_taps = self._ahead
        if abs(at - now) > 1e-9:
            raise RuntimeError(f"share clock {at} != parent clock {now}")
        self._ahead = None
        world, units, taps = self.world, self.units, self.taps
        world.deliver(datagrams)
        world.step_nodes(now, units)
        node_taps = _drain(taps)
        formations = None
        if world.record_due(now):
            for unit in units:
                world.record_unit(unit, now)
            formations = world.formations_in_use(units)
        sent, self.outbox.sent = self.outbox.sent, []
        return positions, sent, vehicle_taps, node_taps, formations


def _drain(taps: dict[int, Frames]) -> dict[int, Frames]:
    out = {s: list(f) for s, f in taps.items() if f}
    for f in taps.values():
        f.clear()
    return out


def _worker(world: World, mine: list[int], conn: Connection, tapping: bool,
            spin: bool) -> None:
    """A worker's loop (in the forked process): see the module docstring."""
    world.units = {s: world.units[s] for s in mine}
    world.faults.pending = [f for f in world.faults.pending if f.sysid in world.units]
    world.tap = None  # the share's senders and wires tap into its lists
    share = _Share(world, mine, tapping)
    try:
        while True:
            _wait(conn, spin)
            command, payload = conn.recv()
            if command == "tick":
                t, datagrams, ahead = payload
                conn.send(("ok", share.tick(t, datagrams)))
                if ahead:
                    share.advance()
            elif command == "results":
                conn.send(("ok", ({s: u.recorder for s, u in world.units.items()},
                                  World.vehicle_summary(world))))
            elif command == "stop":
                conn.send(("ok", None))
                return
            else:
                raise ValueError(f"unknown command {command!r}")
    except Exception:  # noqa: BLE001 - reported to the parent, which raises it
        conn.send(("error", traceback.format_exc()))


def _collector(frames: Frames) -> Callable[[float, bytes], None]:
    def tap(now: float, data: bytes) -> None:
        frames.append((now, bytes(data)))

    return tap


def _sender(world: World, sysid: int, outbox: _Outbox,
            frames: Frames | None) -> Callable[[bytes], None]:
    """A unit's bus endpoint ``deliver`` in a share: ``World``'s sender, with the radio and the
    tap replaced by the share's outbox and the unit's tap list."""

    def send(data: bytes) -> None:
        if sysid in world._muted:
            return
        now = world.clock.now()
        if frames is not None:
            frames.append((now, bytes(data)))
        outbox.send(sysid, data, now)

    return send


class ParallelWorld:
    """``world`` run by ``workers`` forked processes; ``run``, ``trace``, ``vehicle_summary`` as on
    :class:`World`. Use it as a context manager (or call :meth:`close`): the workers stop there.
    The ``world`` object itself stays at the state it was forked in, but for its clock, radio,
    fault log, formation log and (after :meth:`trace`) the recorders."""

    def __init__(self, world: World, workers: int | None = None) -> None:
        self.world = world
        n = default_workers(world) if workers is None else int(workers)
        if n < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        if threading.active_count() > 1:
            raise RuntimeError(
                "sitl.parallel forks its workers, which is unsafe with other threads running "
                f"({threading.active_count() - 1} besides this one): run it from a process of its "
                "own (sitl run --workers N)")
        self.shares = partition(world, min(n, len(world.units)))
        self.owner = {s: k for k, share in enumerate(self.shares) for s in share}
        self._order = list(world.units)  # the vehicle order a single process steps in
        self._positions: dict[int, tuple[float, float, float]] = {}
        for sysid in world.units:
            world.radio.set_position_fn(sysid, self._position_fn(sysid))
        self._summary: dict[int, dict[str, Any]] | None = None
        context = multiprocessing.get_context("fork")
        self._conns: list[Connection] = []
        self._procs = []
        tapping = world.tap is not None
        #: spin while waiting (module docstring): only with a core for every process
        self.spin = len(self.shares) <= (os.cpu_count() or 1)
        # The first share steps here, between sending the others their tick and reading them.
        for share in self.shares[1:]:
            parent_end, child_end = context.Pipe()
            proc = context.Process(target=_worker,
                                   args=(world, share, child_end, tapping, self.spin),
                                   daemon=True)
            proc.start()
            child_end.close()
            self._conns.append(parent_end)
            self._procs.append(proc)
        self._own = _Share(world, self.shares[0], tapping)

    def _position_fn(self, sysid: int) -> Callable[[], Any]:
        return lambda: self._positions.get(sysid)

    # ------------------------------------------------------------------ running

    def _ask(self, command: str, payloads: list[Any],
             meanwhile: Callable[[], Any] | None = None) -> list[Any]:
        """Send each worker its command, run ``meanwhile`` here (its result first in the list),
        then collect the workers' answers."""
        for conn, payload in zip(self._conns, payloads, strict=True):
            conn.send((command, payload))
        answers = [] if meanwhile is None else [meanwhile()]
        for conn in self._conns:
            _wait(conn, self.spin)
            status, value = conn.recv()
            if status != "ok":
                self.close()
                raise RuntimeError(f"simulation worker failed:\n{value}")
            answers.append(value)
        return answers

    def tick(self, ahead: bool = False) -> float:
        """Advance one tick in every worker; returns the new simulated time. With ``ahead``
        every process steps its vehicles to the next tick once it has answered (module
        docstring)."""
        world = self.world
        own = self._own
        t = own.stepped_to if own.stepped_to is not None else own.advance()
        due: list[list[tuple[int, bytes]]] = [[] for _ in self.shares]
        for dst, data in world.radio.deliver_due(t):
            k = self.owner.get(dst)
            if k is not None:
                due[k].append((dst, data))

        def meanwhile() -> tuple[Any, ...]:
            answer = own.tick(t, due[0])
            if ahead:
                own.advance()
            return answer

        answers = self._ask("tick", [(t, d, ahead) for d in due[1:]], meanwhile=meanwhile)
        sent: dict[int, list[bytes]] = {}
        vehicle_taps: dict[int, Frames] = {}
        node_taps: dict[int, Frames] = {}
        in_use: dict[int, Any] = {}
        recorded = False
        for positions, outgoing, vtaps, ntaps, formations in answers:
            self._positions.update(positions)
            for src, data in outgoing:
                sent.setdefault(src, []).append(data)
            vehicle_taps.update(vtaps)
            node_taps.update(ntaps)
            if formations is not None:
                recorded = True
                in_use.update(formations)
        order = self._order
        if world.tap is not None:
            for taps in (vehicle_taps, node_taps):
                for sysid in order:
                    for now, data in taps.get(sysid, ()):
                        world.tap(now, data)
        world.radio.hold_positions(True)
        try:
            for sysid in order:
                for data in sent.get(sysid, ()):
                    world.radio.send(sysid, data, t)
        finally:
            world.radio.hold_positions(False)
        if recorded:
            world.formation_log.append(
                (t, first_formation([(s, in_use[s]) for s in order if s in in_use])))
        return t

    def run(self, duration: float, progress: Callable[[float], None] | None = None) -> None:
        """Tick until ``duration`` more simulated seconds; ``progress(t)`` about once a second."""
        world = self.world
        steps = int(round(duration / world.dt))
        every = max(1, int(round(1.0 / world.dt)))
        for k in range(steps):
            t = self.tick(ahead=k < steps - 1)
            if progress is not None and k % every == 0:
                progress(t)

    # ------------------------------------------------------------------ results

    def _gather(self) -> None:
        world = self.world
        own = {u.sysid: u for u in self._own.units}
        recorders: dict[int, Recorder] = {s: u.recorder for s, u in own.items()}
        mine = World.vehicle_summary(world)
        summary: dict[int, dict[str, Any]] = {s: mine[s] for s in own}
        for recs, summ in self._ask("results", [None] * len(self._conns)):
            recorders.update(recs)
            summary.update(summ)
        for sysid, unit in self.world.units.items():
            unit.recorder = recorders[sysid]
        self._summary = {s: summary[s] for s in self.world.units}

    def trace(self) -> Any:
        """Everything recorded so far (see ``World.trace``)."""
        self._gather()
        return self.world.trace()

    def vehicle_summary(self) -> dict[int, dict[str, Any]]:
        """Each vehicle's end state as its worker has it (see ``World.vehicle_summary``)."""
        self._gather()
        assert self._summary is not None
        return self._summary

    def __getattr__(self, name: str) -> Any:
        # scenario, seed, radio, faults, formation_params, units (as forked) come from the world
        return getattr(self.world, name)

    def close(self) -> None:
        """Stop the workers."""
        for conn in self._conns:
            try:
                conn.send(("stop", None))
                conn.recv()
            except (OSError, EOFError):
                pass
            conn.close()
        for proc in self._procs:
            proc.join(timeout=5.0)
            if proc.is_alive():
                proc.kill()
        self._conns = []
        self._procs = []

    def __enter__(self) -> ParallelWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()
