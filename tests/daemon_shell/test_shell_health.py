"""The daemon's link-health events: one per change of autopilot, position and leader."""

from __future__ import annotations

import logging
import threading
from pathlib import Path

from companion.daemons.health import HealthWatch
from companion.daemons.logs import EventLog
from companion.daemons.sdnotify import SdNotifier
from companion.daemons.shell import DaemonSpec, Shell
from sitl.world import World, load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "field-experiment.yaml"


def test_one_event_per_change_and_a_late_start_reported_once():
    watch = HealthWatch(grace_s=5.0)
    assert [c.event for c in watch.update(0.0, {"autopilot": False, "leader": False})] == []
    assert [c.event for c in watch.update(1.0, {"autopilot": True, "leader": False})] == [
        "autopilot_up"]
    assert watch.update(4.9, {"autopilot": True, "leader": False}) == []
    late = watch.update(5.0, {"autopilot": True, "leader": False})
    assert [(c.event, c.since) for c in late] == [("leader_lost", None)]
    assert watch.update(6.0, {"autopilot": True, "leader": False}) == []
    back = watch.update(7.0, {"autopilot": False, "leader": True})
    assert [(c.event, c.since) for c in back] == [("autopilot_lost", 1.0), ("leader_up", 0.0)]


class _Records(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.records: list[logging.LogRecord] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.records.append(record)


def test_a_truck_whose_autopilot_freezes_is_logged_lost_and_back():
    """The shell's health watch around a real UgvNode in the lockstep world: the autopilot stops
    answering for longer than the vehicle link's timeout, then answers again."""
    world = World(load_scenario(SCENARIO))
    unit = world.units[2]
    records = _Records()
    logger = logging.getLogger("test.health")
    logger.addHandler(records)
    logger.setLevel(logging.INFO)
    spec = DaemonSpec("companion ugv", "ugv", lambda *a: None, lambda *a: {})
    shell = Shell(spec, unit.cfg, EventLog("test.health"), SdNotifier({}), world.clock,
                  threading.Event())

    def run(seconds: float) -> list[tuple[str, int, float | None]]:
        before = len(records.records)
        for _ in range(int(round(seconds / world.dt))):
            shell.watch_health(unit.node, world.tick())
        return [(r.getMessage(), r.levelno, getattr(r, "after_s", None))
                for r in records.records[before:] if r.getMessage() != "autopilot_says"]

    try:
        start = run(15.0)
        assert sorted(e for e, _, _ in start) == ["autopilot_up", "leader_up", "position_up"]
        step = unit.sim.step
        unit.sim.step = lambda now: None  # the autopilot stops answering
        try:
            frozen = run(unit.node.links.vehicle_timeout + 1.0)
        finally:
            unit.sim.step = step
        assert sorted(e for e, _, _ in frozen) == ["autopilot_lost", "position_lost"]
        assert all(level == logging.WARNING and after > 10.0 for _, level, after in frozen)
        back = run(3.0)
        assert sorted(e for e, _, _ in back) == ["autopilot_up", "position_up"]
        assert all(level == logging.INFO and 0.5 < after < 3.0 for _, level, after in back)
        assert run(5.0) == []
        # Now the companion stalls past the autopilot's radio failsafe (0.5 s without a new
        # override, then FS_TIMEOUT): the autopilot holds the truck and says so; the daemon
        # logs that as a warning when it reads it.
        node_step = unit.node.step
        unit.node.step = lambda now: unit.node.own
        try:
            run(0.5 + float(unit.sim.params["FS_TIMEOUT"]) + 1.0)
        finally:
            unit.node.step = node_step
        before = sum(r.getMessage() == "autopilot_says" for r in records.records)
        run(0.2)
        said = [(r.levelno, r.text) for r in records.records
                if r.getMessage() == "autopilot_says"][before:]
        assert (logging.WARNING, "Radio Failsafe") in said
    finally:
        logger.removeHandler(records)
