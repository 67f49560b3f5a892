"""The companions ask for the telemetry they steer by instead of relying on the autopilot's
defaults (docs/protocol.md, "Stream plans"): with the stream defaults of a stock ArduPilot on a
telemetry port (ArduCopter: nothing but HEARTBEAT until asked; Rover: 1 Hz of everything), every
node of the field experiment ends up with the rates it needs and a valid own state."""

from __future__ import annotations

from pathlib import Path

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.streams import DEFAULT_RATES_HZ, StreamScheduler
from sitl.world import World, load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "field-experiment.yaml"

ARDUCOPTER = {m: (1.0 if m == mavlink.MAVLINK_MSG_ID_HEARTBEAT else 0.0) for m in DEFAULT_RATES_HZ}
ARDUROVER = {m: (0.0 if m == mavlink.MAVLINK_MSG_ID_HOME_POSITION else 1.0)
             for m in DEFAULT_RATES_HZ}

ATT = mavlink.MAVLINK_MSG_ID_ATTITUDE
GPI = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT
IMU = mavlink.MAVLINK_MSG_ID_SCALED_IMU
GPS = mavlink.MAVLINK_MSG_ID_GPS_RAW_INT
SYS = mavlink.MAVLINK_MSG_ID_SYS_STATUS
LPN = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
TIME = mavlink.MAVLINK_MSG_ID_SYSTEM_TIME


def test_nodes_get_their_rates_from_stock_ardupilot_defaults() -> None:
    world = World(load_scenario(SCENARIO))
    for unit in world.units.values():
        unit.sim.streams = StreamScheduler(ARDUCOPTER if unit.kind == "heli" else ARDUROVER)
    world.run(6.0)
    for unit in world.units.values():
        rates = {m: round(unit.sim.streams.rate_hz(m), 6) for m in (ATT, GPI, IMU, GPS, SYS, LPN,
                                                                     TIME)}
        if unit.kind == "heli":
            assert rates == {ATT: 50.0, GPI: 50.0, IMU: 50.0, GPS: 5.0, SYS: 1.0, LPN: 0.0,
                             TIME: 0.0}, rates
        else:
            assert rates == {ATT: 10.0, GPI: 10.0, IMU: 0.0, GPS: 5.0, SYS: 1.0, LPN: 0.0,
                             TIME: 0.0}, (unit.sysid, rates)
        assert unit.node.own.valid, unit.sysid
