"""The UGV daemon's start-up parameter check (companion/daemons/autopilot_params.py) against the
emulated Rover in the lockstep field experiment: a set-up truck passes, a truck whose RC3_DZ is
wider than the companion's first throttle step and whose FS_ACTION is "nothing" gets one
``autopilot_param_mismatch`` event for each, naming the parameter, its value and the expected
one; a parameter the autopilot never answers for is reported unread."""

from __future__ import annotations

import json
import logging

from ap_helpers import REPO

from companion.daemons.autopilot_params import Expectation, ParamTap, with_param_check
from companion.daemons.logs import EventLog, JsonFormatter
from sitl.world import World, load_scenario

SCENARIO = REPO / "configs" / "scenarios" / "field-experiment.yaml"


class _Lines(logging.Handler):
    def __init__(self) -> None:
        super().__init__()
        self.setFormatter(JsonFormatter())
        self.lines: list[dict] = []

    def emit(self, record: logging.LogRecord) -> None:
        self.lines.append(json.loads(self.format(record)))


def test_mismatches_logged_one_json_event_each():
    world = World(load_scenario(SCENARIO))
    bad, good, mute = world.units[2], world.units[3], world.units[4]
    assert bad.sim.params.set("RC3_DZ", 40) and bad.sim.params.set("FS_ACTION", 0)
    handler = _Lines()
    logger = logging.getLogger("test.params")
    logger.addHandler(handler)
    logger.setLevel(logging.INFO)
    try:
        for unit in (bad, good, mute):
            with_param_check(unit.node, unit.cfg, world.clock.now, EventLog("test.params"))
            assert isinstance(unit.node.links.vehicle, ParamTap)
        # A parameter this autopilot does not have (Rover's, not emulated) is never answered.
        mute.node.links.vehicle.check.expectations.append(
            Expectation("FS_GCS_ENABLE", "0", "test", lambda v: v == 0))
        for _ in range(int(round(4.0 / world.dt))):
            world.tick()
    finally:
        logger.removeHandler(handler)
    by_sysid = {u.sysid: u.node.links.vehicle.check.reports for u in (bad, good, mute)}
    assert [(e, f["param"], f["value"], f["expected"]) for e, f in by_sysid[2]] == [
        ("autopilot_param_mismatch", "RC3_DZ", 40.0, "<= 30"),
        ("autopilot_param_mismatch", "FS_ACTION", 0.0, "2"),
    ]
    assert [e for e, _ in by_sysid[3]] == ["autopilot_params_ok"]
    assert [(e, f["params"]) for e, f in by_sysid[4]] == [
        ("autopilot_params_unread", ["FS_GCS_ENABLE"])]
    lines = [x for x in handler.lines if x["event"] == "autopilot_param_mismatch"]
    assert [(x["level"], x["param"], x["value"], x["expected"]) for x in lines] == [
        ("warning", "RC3_DZ", 40.0, "<= 30"), ("warning", "FS_ACTION", 0.0, "2")]
    assert all(x["why"] for x in lines)
    # The tap changes nothing else: the checked trucks are driven as before.
    assert good.node.links.vehicle.stats is good.node.links.vehicle._endpoint.stats
