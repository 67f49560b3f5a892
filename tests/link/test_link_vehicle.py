"""Vehicle link: telemetry decoding into VehicleState, command encoders decoded back."""

from __future__ import annotations

import math

import numpy as np
import pytest
from link_helpers import ORIGIN

from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import MemoryLink
from companion.link.vehicle import (
    RC_RELEASE,
    VELOCITY_YAW_TYPE_MASK,
    VehicleTelemetry,
    ardupilot_mode_number,
    arm_disarm,
    companion_heartbeat,
    decode_rc_override,
    rc_channels_override,
    rc_release_all,
    set_mode,
    velocity_yaw_target,
)


def over_the_wire(*messages, sysid=1, compid=1):
    """Send through a MemoryLink as the autopilot and return what the companion decodes."""
    autopilot, companion = MemoryLink.pair(sysid, compid, 255, 191)
    for m in messages:
        autopilot.send(m)
    return companion.poll()


def autopilot_stream(fix=mavlink.GPS_FIX_TYPE_3D_FIX, armed=True, mode=15):
    lat_e7, lon_e7, alt_mm = ORIGIN.position_to_int(np.array([30.0, 40.0, 2.0]))
    base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    if armed:
        base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    return [
        mavlink.MAVLink_heartbeat_message(
            mavlink.MAV_TYPE_GROUND_ROVER, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, base, mode,
            mavlink.MAV_STATE_ACTIVE, 3,
        ),
        mavlink.MAVLink_gps_raw_int_message(5_000_000, fix, lat_e7, lon_e7, alt_mm, 80, 120,
                                            150, 9000, 11),
        mavlink.MAVLink_global_position_int_message(4000, lat_e7, lon_e7, alt_mm, 2000,
                                                    200, 100, -30, 4500),
        mavlink.MAVLink_attitude_message(4000, 0.05, -0.02, math.radians(45.0), 0.1, 0.2, 0.3),
        mavlink.MAVLink_scaled_imu_message(4000, 0, 0, -1000, 0, 0, 0, 0, 0, 0),
        mavlink.MAVLink_sys_status_message(1, 1, 1, 0, 12600, 100, 80, 0, 0, 0, 0, 0, 0),
    ]


def test_telemetry_becomes_vehicle_state():
    tel = VehicleTelemetry(ORIGIN)
    for m in over_the_wire(*autopilot_stream()):
        assert tel.update(m, now=100.0)
    s = tel.state(100.5)
    assert s.valid and s.armed and s.mode == "GUIDED"
    assert np.linalg.norm(s.position - [30.0, 40.0, 2.0]) < 0.02
    assert np.allclose(s.velocity, [1.0, 2.0, 0.3])
    assert s.heading == pytest.approx(math.radians(45.0))
    assert (s.roll, s.pitch) == pytest.approx((0.05, -0.02))
    assert np.allclose(s.angular_rate, [0.1, 0.2, 0.3])
    assert np.allclose(s.acceleration, [0.0, 0.0, -9.80665])
    assert s.time == 100.0 and tel.autopilot_time == 4.0
    assert tel.health.gps_fix == 3 and tel.health.satellites == 11
    assert tel.health.battery_voltage == pytest.approx(12.6)
    assert not tel.state(101.5).valid


def test_highres_imu_and_heading_from_hdg_without_attitude():
    tel = VehicleTelemetry(ORIGIN, require_gps_fix=False)
    stream = [m for m in autopilot_stream() if m.get_type() != "ATTITUDE"]
    stream.append(mavlink.MAVLink_highres_imu_message(1, 0.5, -0.5, -9.7, 0, 0, 0, 0, 0, 0, 0, 0,
                                                      0, 0, 0))
    tel.update_all(over_the_wire(*stream), now=1.0)
    s = tel.state(1.0)
    assert s.heading == pytest.approx(math.radians(45.0))
    assert np.allclose(s.acceleration, [0.5, -0.5, -9.7], atol=1e-6)


@pytest.mark.parametrize("fix", [mavlink.GPS_FIX_TYPE_NO_FIX, mavlink.GPS_FIX_TYPE_2D_FIX])
def test_no_3d_fix_is_invalid(fix):
    tel = VehicleTelemetry(ORIGIN)
    tel.update_all(over_the_wire(*autopilot_stream(fix=fix)), now=1.0)
    assert not tel.state(1.0).valid


def test_no_gps_message_is_invalid_and_disarmed_heartbeat():
    tel = VehicleTelemetry(ORIGIN)
    stream = [m for m in autopilot_stream(armed=False, mode=4) if m.get_type() != "GPS_RAW_INT"]
    tel.update_all(over_the_wire(*stream), now=1.0)
    s = tel.state(1.0)
    assert not s.valid and not s.armed and s.mode == "HOLD"


def test_other_systems_and_gcs_heartbeats_ignored():
    tel = VehicleTelemetry(ORIGIN)
    tel.update_all(over_the_wire(*autopilot_stream()), now=1.0)
    gcs = mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GCS, mavlink.MAV_AUTOPILOT_INVALID,
                                            0, 0, 0, 3)
    intruder = autopilot_stream(armed=False)
    tel.update_all(over_the_wire(gcs, sysid=1) + over_the_wire(*intruder, sysid=9), now=1.1)
    s = tel.state(1.1)
    assert s.armed and tel.autopilot_sysid == 1
    assert tel.ignored == 1 + len(intruder)


def test_rc_override_encoding():
    (msg,) = over_the_wire(rc_channels_override(1, 1, {1: 1700, 3: 1500, 8: RC_RELEASE,
                                                       9: 1200, 12: RC_RELEASE}))
    assert msg.get_type() == "RC_CHANNELS_OVERRIDE"
    assert (msg.target_system, msg.target_component) == (1, 1)
    assert (msg.chan1_raw, msg.chan2_raw, msg.chan3_raw, msg.chan8_raw) == (1700, 65535, 1500, 0)
    assert (msg.chan9_raw, msg.chan10_raw, msg.chan12_raw) == (1200, 0, 65534)
    assert decode_rc_override(msg) == {1: 1700, 3: 1500, 8: RC_RELEASE, 9: 1200,
                                       12: RC_RELEASE}


def test_rc_release_all():
    (msg,) = over_the_wire(rc_release_all(1, 1))
    assert [getattr(msg, f"chan{c}_raw") for c in range(1, 9)] == [0] * 8
    assert [getattr(msg, f"chan{c}_raw") for c in range(9, 19)] == [65534] * 10
    assert decode_rc_override(msg) == dict.fromkeys(range(1, 19), RC_RELEASE)


@pytest.mark.parametrize("channels", [{0: 1500}, {19: 1500}, {1: 70000}, {2: -5}, {3: 65534}])
def test_rc_override_rejects_bad_channels(channels):
    with pytest.raises(ValueError):
        rc_channels_override(1, 1, channels)


def test_velocity_yaw_target_encoding():
    (msg,) = over_the_wire(velocity_yaw_target(1, 1, np.array([2.0, 1.0, 0.5]), math.pi / 2,
                                               time_boot_ms=777))
    assert msg.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    assert msg.coordinate_frame == mavlink.MAV_FRAME_LOCAL_NED
    assert msg.type_mask == VELOCITY_YAW_TYPE_MASK == 0b0000_1001_1100_0111
    assert (msg.vx, msg.vy, msg.vz) == pytest.approx((1.0, 2.0, -0.5))
    assert msg.yaw == pytest.approx(0.0, abs=1e-7)
    assert msg.time_boot_ms == 777 and msg.target_system == 1
    (free,) = over_the_wire(velocity_yaw_target(1, 1, np.array([0.0, -1.0]), None))
    assert free.type_mask & mavlink.POSITION_TARGET_TYPEMASK_YAW_IGNORE
    assert (free.vx, free.vy) == pytest.approx((-1.0, 0.0))
    with pytest.raises(ValueError):
        velocity_yaw_target(1, 1, np.array([np.nan, 0.0]), 0.0)


def test_arm_disarm_and_set_mode():
    arm, disarm, forced, mode = over_the_wire(
        arm_disarm(1, 1, True),
        arm_disarm(1, 1, False),
        arm_disarm(1, 1, False, force=True),
        set_mode(1, 1, mavlink.MAV_TYPE_GROUND_ROVER, "GUIDED"),
    )
    assert arm.command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM and arm.param1 == 1.0
    assert disarm.param1 == 0.0 and disarm.param2 == 0.0
    assert forced.param2 == 21196.0
    assert mode.command == mavlink.MAV_CMD_DO_SET_MODE
    assert mode.param1 == mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED and mode.param2 == 15.0
    assert ardupilot_mode_number(mavlink.MAV_TYPE_HELICOPTER, "land") == 9
    with pytest.raises(ValueError):
        ardupilot_mode_number(mavlink.MAV_TYPE_GROUND_ROVER, "NOSUCHMODE")


def test_companion_heartbeat():
    (hb,) = over_the_wire(companion_heartbeat(), sysid=255, compid=191)
    assert hb.type == mavlink.MAV_TYPE_ONBOARD_CONTROLLER
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_INVALID
    assert hb.get_srcComponent() == 191
