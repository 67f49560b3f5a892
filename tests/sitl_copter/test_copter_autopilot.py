"""SimVehicle kind "copter": ArduCopter modes, arming, take-off, GUIDED targets, timeout, LAND."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from pymavlink import mavutil
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair
from sitl.model_params import create_model, load_vehicle
from sitl.sensors import sensor_suite

REPO = Path(__file__).resolve().parents[2]
ORIGIN = (47.3977, 8.5456, 488.0)
SYSID = 7
STEP = 0.05
VEL_MASK = 0b0000_1101_1100_0111  # velocity only (position, accel, yaw, yaw rate ignored)
POS_MASK = 0b0000_1101_1111_1000  # position only


class Harness:
    """A copter SimVehicle and a pymavlink ground station on an in-memory pipe."""

    def __init__(self, sensors: bool = True, seed: int = 1) -> None:
        cfg = load_vehicle(REPO / "configs/vehicles/notional-uav.yaml")
        rng = np.random.default_rng(seed)
        self.model = create_model(cfg, rng=rng)
        a, b = memory_pair()
        self.vehicle = SimVehicle(self.model, a, SYSID, origin=ORIGIN,
                                  sensors=sensor_suite(cfg.sensors, rng) if sensors else None,
                                  physics_dt=0.02)
        self.gcs = b
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.log: list[tuple[float, object]] = []
        self.t = 0.0

    def run(self, seconds: float) -> None:
        for _ in range(int(round(seconds / STEP))):
            self.t += STEP
            self.vehicle.step(self.t)
            for chunk in self.gcs.recv_bytes():
                for m in self.mav.parse_buffer(chunk) or []:
                    self.log.append((self.t, m))

    def send(self, msg) -> None:
        self.gcs.send_bytes(msg.pack(self.mav))

    def command(self, cmd: int, *params: float) -> int:
        p = list(params) + [0.0] * (7 - len(params))
        self.send(mavlink.MAVLink_command_long_message(SYSID, 1, cmd, 0, *p))
        self.run(STEP)
        acks = [m for _, m in self.log if m.get_type() == "COMMAND_ACK" and m.command == cmd]
        return acks[-1].result

    def mode(self, number: int) -> int:
        return self.command(mavlink.MAV_CMD_DO_SET_MODE,
                            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, number)

    def arm(self, on: bool = True) -> int:
        return self.command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1.0 if on else 0.0)

    def target(self, mask: int, pos=(0.0, 0.0, 0.0), vel=(0.0, 0.0, 0.0)) -> None:
        """A SET_POSITION_TARGET_LOCAL_NED in ENU terms (converted to NED here)."""
        self.send(mavlink.MAVLink_set_position_target_local_ned_message(
            0, SYSID, 1, mavlink.MAV_FRAME_LOCAL_NED, mask, pos[1], pos[0], -pos[2],
            vel[1], vel[0], -vel[2], 0, 0, 0, 0, 0))

    def airborne(self, altitude: float = 10.0) -> None:
        self.run(1.0)
        assert self.mode(4) == mavlink.MAV_RESULT_ACCEPTED
        assert self.arm() == mavlink.MAV_RESULT_ACCEPTED
        assert self.command(mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, altitude) == \
            mavlink.MAV_RESULT_ACCEPTED
        self.run(altitude / 2.5 + 4.0)

    @property
    def truth(self):
        return self.vehicle.truth

    def heartbeats(self):
        return [m for _, m in self.log if m.get_type() == "HEARTBEAT"]


def test_heartbeat_is_an_arducopter_quadrotor():
    h = Harness()
    h.run(1.5)
    hb = h.heartbeats()[-1]
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert mavutil.mode_string_v10(hb) == "STABILIZE"
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    for number, name in ((4, "GUIDED"), (17, "BRAKE"), (9, "LAND"), (0, "STABILIZE")):
        assert h.mode(number) == mavlink.MAV_RESULT_ACCEPTED
        h.run(1.0)
        assert mavutil.mode_string_v10(h.heartbeats()[-1]) == name
    assert h.mode(6) == mavlink.MAV_RESULT_FAILED  # RTL is not implemented


def test_arming_rules():
    h = Harness()
    h.run(1.0)
    over = [65535] * 18
    over[2] = 1600  # throttle stick up
    h.send(mavlink.MAVLink_rc_channels_override_message(SYSID, 1, *over))
    assert h.arm() == mavlink.MAV_RESULT_FAILED  # STABILIZE: throttle too high
    over[2] = 1000
    h.send(mavlink.MAVLink_rc_channels_override_message(SYSID, 1, *over))
    assert h.arm() == mavlink.MAV_RESULT_ACCEPTED
    assert h.truth.rotor_rpm > 0  # motors spin armed
    assert h.arm(False) == mavlink.MAV_RESULT_ACCEPTED
    assert h.truth.rotor_rpm == 0


def test_takeoff_only_armed_in_guided_on_the_ground():
    h = Harness()
    h.run(1.0)
    takeoff = (mavlink.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 10.0)
    assert h.command(*takeoff) == mavlink.MAV_RESULT_FAILED  # disarmed
    h.mode(4)
    h.arm()
    assert h.command(*takeoff) == mavlink.MAV_RESULT_ACCEPTED
    climb = 0.0
    for _ in range(200):
        h.run(STEP)
        climb = max(climb, h.truth.velocity[2])
        horizontal = math.hypot(*h.truth.velocity[:2])
        assert horizontal < 0.5  # straight up
    assert climb == pytest.approx(2.5, abs=0.05)
    assert h.truth.position[2] == pytest.approx(10.0, abs=0.7)
    assert h.command(*takeoff) == mavlink.MAV_RESULT_FAILED  # already flying
    assert h.arm(False) == mavlink.MAV_RESULT_FAILED  # no disarm in the air


def test_velocity_target_is_held_then_times_out_to_a_hover():
    h = Harness()
    h.airborne()
    for _ in range(40):  # 10 s at 4 Hz
        h.target(VEL_MASK, vel=(3.0, -1.0, 0.0))
        h.run(0.25)
    v = h.truth.velocity
    assert v[0] == pytest.approx(3.0, abs=0.3) and v[1] == pytest.approx(-1.0, abs=0.3)
    assert h.truth.position[2] == pytest.approx(10.0, abs=1.0)  # zero vz holds the altitude
    last = h.t - 0.25
    h.run(2.5)  # within GUID_TIMEOUT: still flying the target
    assert math.hypot(*h.truth.velocity[:2]) > 2.5
    h.run(1.5)  # past 3 s: braking
    assert h.vehicle.stats["guided_timeouts"] == 1
    h.run(3.0)
    stopped = h.truth.position[:2].copy()
    h.run(5.0)
    assert math.hypot(*h.truth.velocity[:2]) < 0.2
    assert np.linalg.norm(h.truth.position[:2] - stopped) < 1.0  # holds where it stopped
    assert h.t - last > 3.0


def test_position_target_is_reached_and_held_without_timeout():
    h = Harness()
    h.airborne()
    h.target(POS_MASK, pos=(20.0, 10.0, 12.0))
    h.run(20.0)
    p = h.truth.position
    assert np.linalg.norm(p - np.array([20.0, 10.0, 12.0])) < 1.0
    assert h.vehicle.stats["guided_timeouts"] == 0


def test_targets_refused_outside_guided_or_disarmed():
    h = Harness()
    h.run(1.0)
    h.mode(4)
    h.target(VEL_MASK, vel=(1.0, 0.0, 0.0))  # disarmed
    h.run(0.1)
    assert h.vehicle.stats["guided_refused"] == 1
    h.mode(17)
    h.target(VEL_MASK, vel=(1.0, 0.0, 0.0))
    h.run(0.1)
    assert h.vehicle.stats["guided_refused"] == 2


def test_land_descends_and_disarms_on_the_ground():
    h = Harness()
    h.airborne(altitude=15.0)
    h.target(VEL_MASK, vel=(2.0, 0.0, 0.0))
    h.run(0.5)
    assert h.mode(9) == mavlink.MAV_RESULT_ACCEPTED
    sink_high = sink_low = 0.0
    for _ in range(int(40 / STEP)):
        h.run(STEP)
        z, vz = h.truth.position[2], -h.truth.velocity[2]
        if z > 12.0:
            sink_high = max(sink_high, vz)
        elif 1.0 < z < 8.0:
            sink_low = max(sink_low, vz)
        if not h.vehicle.armed:
            break
    assert sink_high == pytest.approx(1.5, abs=0.1)  # WPNAV_SPEED_DN above LAND_ALT_LOW
    assert sink_low == pytest.approx(0.5, abs=0.1)  # LAND_SPEED below it
    assert not h.vehicle.armed and h.truth.on_ground and not h.truth.crashed
    texts = [t for _, _, t in h.vehicle.statustexts]
    assert "Land complete: Disarming motors" in texts


def test_auto_disarm_on_the_ground():
    h = Harness()
    h.run(1.0)
    h.mode(4)
    h.arm()
    h.run(9.0)
    assert h.vehicle.armed
    h.run(2.0)
    assert not h.vehicle.armed  # DISARM_DELAY 10 s


def test_brake_mode_stops_and_holds():
    h = Harness()
    h.airborne()
    for _ in range(12):
        h.target(VEL_MASK, vel=(4.0, 0.0, 0.0))
        h.run(0.25)
    h.mode(17)
    h.run(4.0)
    held = h.truth.position.copy()
    h.run(4.0)
    assert np.linalg.norm(h.truth.position - held) < 0.5
