"""The UAV daemon's start-up parameter check (companion/daemons/autopilot_params.py,
uav_expectations) against the emulated TradHeli in the lockstep field experiment: the set-up
heli passes; one whose ESC output is not RCIN8 passthrough and whose FS_THR_VALUE is above the
companion's lowest collective pulse gets one ``autopilot_param_mismatch`` each; the .parm file
meets the check."""

from __future__ import annotations

from ap_helpers import REPO
from test_parm_files import FILES, read_parm

from companion.config import load
from companion.daemons.autopilot_params import ParamTap, uav_expectations, with_param_check
from companion.daemons.logs import EventLog
from sitl.world import World, load_scenario

SCENARIO = REPO / "configs" / "scenarios" / "field-experiment.yaml"


def test_the_heli_file_meets_the_companions_start_up_check():
    import companion.config.uav  # noqa: F401  (registers kind: uav)

    values = read_parm(FILES["heli"])
    cfg = load(REPO / "configs" / "fleet" / "uav-1.yaml").config
    failing = [(e.param, values.get(e.param), e.expected) for e in uav_expectations(cfg)
               if e.param not in values or not e.ok(values[e.param])]
    assert failing == []


def test_heli_mismatches_logged_one_event_each():
    world = World(load_scenario(SCENARIO))
    uav = world.units[1]
    assert uav.cfg.kind == "uav"
    assert uav.sim.params.set("SERVO8_FUNCTION", 31) and uav.sim.params.set("FS_THR_VALUE", 1010)
    with_param_check(uav.node, uav.cfg, world.clock.now, EventLog("test.heli.params"))
    assert isinstance(uav.node.links.vehicle, ParamTap)
    for _ in range(int(round(3.0 / world.dt))):
        world.tick()
    reports = uav.node.links.vehicle.check.reports
    assert [(e, f["param"], f["value"], f["expected"]) for e, f in reports] == [
        ("autopilot_param_mismatch", "SERVO8_FUNCTION", 31.0, "58"),
        ("autopilot_param_mismatch", "FS_THR_VALUE", 1010.0, "< 1000"),
    ]
