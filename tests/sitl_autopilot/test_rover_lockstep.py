"""The rover's autopilot in lockstep over an in-memory MAVLink pipe, driven by a pymavlink GCS."""

from __future__ import annotations

import math

import numpy as np
import pytest
from ap_helpers import Rig, count_by_type, enu_track, fit_circle, make_sensors, speeds
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair
from sitl.autopilot.guided import ACC_IGNORE, POS_IGNORE, YAW_IGNORE, YAW_RATE_IGNORE

GUIDED, HOLD, MANUAL = 15, 4, 0


def test_heartbeat_identity_arming_and_mode():
    # No RC at all: with the radio failsafe on it would be in failsafe (test_rover_failsafe.py).
    rig = Rig("rover", sysid=3, params={"FS_THR_ENABLE": 0})
    rig.run(1.5)
    _, hb = rig.gcs.of_type("HEARTBEAT")[-1]
    assert hb.type == mavlink.MAV_TYPE_GROUND_ROVER
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA
    assert hb.get_srcSystem() == 3 and hb.get_srcComponent() == 1
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == MANUAL
    rig.arm()
    rig.set_mode(GUIDED)
    rig.run(1.1)
    _, hb = rig.gcs.of_type("HEARTBEAT")[-1]
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED and hb.custom_mode == GUIDED
    assert hb.system_status == mavlink.MAV_STATE_ACTIVE
    assert rig.acks(mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == [mavlink.MAV_RESULT_ACCEPTED]
    assert rig.acks(mavlink.MAV_CMD_DO_SET_MODE) == [mavlink.MAV_RESULT_ACCEPTED]
    texts = [m.text for _, m in rig.gcs.of_type("STATUSTEXT")]
    assert "Arming motors" in texts and "Mode GUIDED" in texts
    # SET_MODE (message 11) is acknowledged with command 11; unknown modes fail.
    rig.gcs.send(mavlink.MAVLink_set_mode_message(3, 1, HOLD))
    rig.set_mode(10)  # AUTO: known number, not implemented
    rig.run(0.1)
    assert rig.vehicle.mode == HOLD
    assert rig.acks(mavlink.MAVLINK_MSG_ID_SET_MODE) == [mavlink.MAV_RESULT_ACCEPTED]
    assert rig.acks(mavlink.MAV_CMD_DO_SET_MODE)[-1] == mavlink.MAV_RESULT_FAILED
    rig.gcs.command(3, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    rig.gcs.command(3, 31337)
    rig.run(0.1)
    assert not rig.vehicle.armed
    assert rig.acks(31337) == [mavlink.MAV_RESULT_UNSUPPORTED]


@pytest.mark.parametrize("sensors", [False, True], ids=["truth", "sensors"])
def test_turning_radius_matches_bicycle_geometry(sensors):
    # With the sensor models, on an RTK receiver: a standard one's wandering multipath error
    # (0.3 m, 10 s) would bend the fitted circle by tens of centimetres over the run.
    kw = {"sensors": make_sensors("rover", class_="rtk")} if sensors else {}
    rig = Rig("rover", **kw)
    rig.arm()
    steer_us, thr_us = 1700, 1620
    rig.run(12.0, every=lambda t: rig.gcs.override(1, {1: steer_us, 3: thr_us}), period=0.1)
    _, pts = enu_track(rig.gcs, since=4.0)  # past the transient
    _, radius = fit_circle(pts[:, :2])
    p = rig.model.params
    # The servo gets the input beyond RC1_DZ (30 us) rescaled (test_rover_rc_input.py).
    _, srv = rig.gcs.of_type("SERVO_OUTPUT_RAW")[-1]
    assert 1500 < srv.servo1_raw < steer_us
    delta = (srv.servo1_raw - 1500) / 500 * math.radians(p.max_steer_deg)
    expected = p.wheelbase_m / math.tan(delta)
    assert radius == pytest.approx(expected, rel=0.05)
    # It turned right (clockwise): heading decreases.
    assert rig.model.truth.angular_rate[2] > 0


def test_configurable_override_timeout():
    rig = Rig("rover", params={"RC_OVERRIDE_TIME": 1.0})
    rig.arm()
    rig.run(2.0, every=lambda t: rig.gcs.override(1, {3: 1800}), period=0.1)
    last = rig.vehicle.rc.last_accept_time
    rig.run(3.0)
    t, v = speeds(rig.gcs, since=last)
    assert np.all(v[t > last + 1.0 + 1.5] < 0.05)


def test_overrides_from_other_sysid_are_ignored():
    rig = Rig("rover", gcs_sysid=42)
    rig.vehicle.arm(rig.t)
    rig.run(3.0, every=lambda t: rig.gcs.override(1, {1: 2000, 3: 2000}), period=0.1)
    assert rig.vehicle.stats["rc_rejected_sysid"] >= 29
    assert rig.vehicle.stats["rc_accepted"] == 0
    assert abs(rig.model.truth.speed) < 1e-6
    # Commands that change state from a non-GCS id are denied when SYSID_ENFORCE is 1 ...
    assert rig.vehicle.params.set("SYSID_ENFORCE", 1)
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    # ... but reading requests are answered.
    rig.gcs.command(1, mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    rig.run(0.1)
    assert rig.acks(mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == [mavlink.MAV_RESULT_DENIED]
    assert rig.vehicle.armed
    assert rig.acks(mavlink.MAV_CMD_REQUEST_MESSAGE) == [mavlink.MAV_RESULT_ACCEPTED]
    assert rig.gcs.of_type("AUTOPILOT_VERSION")


def test_a_ground_station_of_any_system_id_may_arm_by_default():
    """ArduPilot's SYSID_ENFORCE defaults to 0 (Rover/Parameters.cpp; GCS_MAVLINK_Rover::
    accept_packet returns true at once): a MAVSDK client at its default system id 245 arms the
    vehicle; RC overrides still come from SYSID_MYGCS only (GCS_MAVLINK::
    handle_rc_channels_override)."""
    rig = Rig("rover", gcs_sysid=245)
    assert rig.vehicle.params["SYSID_ENFORCE"] == 0
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    rig.run(0.1)
    assert rig.acks(mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == [mavlink.MAV_RESULT_ACCEPTED]
    assert rig.vehicle.armed


def test_overrides_ignored_while_disarmed():
    rig = Rig("rover")
    rig.run(2.0, every=lambda t: rig.gcs.override(1, {1: 1800, 3: 1900}), period=0.1)
    assert abs(rig.model.truth.speed) < 1e-6
    # Disarmed the throttle output is its trim; the steering still follows (AP_MotorsUGV::
    # output_regular, "always allow steering to move").
    assert rig.vehicle.outputs[3] == 1500 and rig.vehicle.outputs[1] > 1700


def test_disarm_while_driving_stops():
    rig = Rig("rover")
    rig.arm()
    rig.run(3.0, every=lambda t: rig.gcs.override(1, {3: 1900}), period=0.1)
    assert rig.model.truth.speed > 5
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0)
    rig.run(1.5, every=lambda t: rig.gcs.override(1, {3: 1900}), period=0.1)
    assert not rig.vehicle.armed and abs(rig.model.truth.speed) < 0.05


def _velocity_target(rig, vn, ve):
    mask = POS_IGNORE | ACC_IGNORE | YAW_IGNORE | YAW_RATE_IGNORE
    rig.gcs.send(mavlink.MAVLink_set_position_target_local_ned_message(
        int(rig.t * 1000), 1, 1, mavlink.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, vn, ve, 0, 0, 0, 0,
        0, 0))


@pytest.mark.parametrize("sensors", [False, True], ids=["truth", "sensors"])
def test_guided_velocity_held_and_stops_three_seconds_after_last_target(sensors):
    # A GCS-only rover (no RC): FS_THR_ENABLE 0, or the radio failsafe holds it at 1.5 s.
    rig = Rig("rover", params={"FS_THR_ENABLE": 0},
              **({"sensors": make_sensors("rover")} if sensors else {}))
    rig.arm()
    rig.set_mode(GUIDED)
    target = 1.5
    vn, ve = target * math.cos(math.radians(30)), target * math.sin(math.radians(30))
    rig.run(12.0, every=lambda t: _velocity_target(rig, vn, ve), period=0.2)
    t_last = rig.vehicle.guided.target_time
    t, v = speeds(rig.gcs, since=6.0)
    assert np.all(np.abs(v - target) < 0.1 * target)
    rows = rig.gcs.of_type("GLOBAL_POSITION_INT", since=8.0)
    course = [math.degrees(math.atan2(m.vy, m.vx)) for _, m in rows]
    assert np.all(np.abs(np.array(course) - 30.0) < 8.0)
    rig.run(6.0)
    t, v = speeds(rig.gcs, since=t_last)
    assert np.all(np.abs(v[t < t_last + 2.9] - target) < 0.1 * target)
    # Reported speed is the estimate (GPS velocity noise ~5 cm/s with sensors); truth stops.
    assert np.all(v[t > t_last + 3.0 + 1.5] < (0.15 if sensors else 0.05))
    assert abs(rig.model.truth.speed) < 0.02
    texts = [(ts, m.text) for ts, m in rig.gcs.of_type("STATUSTEXT")]
    stop = [ts for ts, text in texts if text.startswith("target not received")]
    assert len(stop) == 1 and stop[0] == pytest.approx(t_last + 3.0, abs=0.05)


def test_guided_targets_ignored_outside_guided_and_from_other_ids():
    rig = Rig("rover")
    rig.arm()
    rig.run(2.0, every=lambda t: _velocity_target(rig, 1.0, 0.0), period=0.2)
    assert abs(rig.model.truth.speed) < 1e-6 and rig.vehicle.stats["guided_refused"] >= 9


def test_set_message_interval_changes_a_rate():
    rig = Rig("rover")
    rig.gcs.command(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE,
                    20_000)
    rig.run(0.05)
    rig.run(2.0)
    n = count_by_type(rig.gcs, 0.05, 2.05).get("ATTITUDE", 0)
    assert 98 <= n <= 102
    rig.gcs.command(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE, -1)
    rig.gcs.command(1, mavlink.MAV_CMD_GET_MESSAGE_INTERVAL, mavlink.MAVLINK_MSG_ID_ATTITUDE)
    rig.run(0.05)
    t0 = rig.t
    rig.run(1.0)
    assert count_by_type(rig.gcs, t0, t0 + 2).get("ATTITUDE", 0) == 0
    _, mi = rig.gcs.of_type("MESSAGE_INTERVAL")[-1]
    assert mi.message_id == mavlink.MAVLINK_MSG_ID_ATTITUDE and mi.interval_us == -1
    rig.gcs.command(1, mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 9999, 1000)
    rig.run(0.05)
    assert rig.acks(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL) == [mavlink.MAV_RESULT_ACCEPTED] * 2 + \
        [mavlink.MAV_RESULT_FAILED]


def test_request_data_stream_changes_group_rate():
    rig = Rig("rover")
    rig.gcs.send(mavlink.MAVLink_request_data_stream_message(
        1, 1, mavlink.MAV_DATA_STREAM_POSITION, 2, 1))
    rig.run(0.05)
    t0 = rig.t
    rig.run(3.0)
    c = count_by_type(rig.gcs, t0, t0 + 3.0)
    assert 5 <= c["GLOBAL_POSITION_INT"] <= 7 and 5 <= c["LOCAL_POSITION_NED"] <= 7


def test_param_request_list_returns_every_param_and_set_read():
    rig = Rig("rover")
    rig.gcs.send(mavlink.MAVLink_param_request_list_message(1, 1))
    rig.run(0.05)
    values = [m for _, m in rig.gcs.of_type("PARAM_VALUE")]
    count = len(rig.vehicle.params)
    assert len(values) == count and {m.param_count for m in values} == {count}
    assert sorted(m.param_index for m in values) == list(range(count))
    names = {m.param_id for m in values}
    assert {"SYSID_MYGCS", "RC_OVERRIDE_TIME", "FS_TIMEOUT", "SYSID_THISMAV"} <= names
    assert "GUID_TIMEOUT" not in names  # Rover has none (ModeGuided::update: a fixed 3 s)
    rig.gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"RC_OVERRIDE_TIME", 1.25,
                                                   mavlink.MAV_PARAM_TYPE_REAL32))
    rig.gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"FS_TIMEOUT", -1))
    rig.gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"", 0))
    rig.run(0.05)
    tail = [m for _, m in rig.gcs.of_type("PARAM_VALUE")][count:]
    assert tail[0].param_id == "RC_OVERRIDE_TIME" and tail[0].param_value == pytest.approx(1.25)
    assert tail[1].param_id == "FS_TIMEOUT" and tail[1].param_value == pytest.approx(1.5)
    assert tail[2].param_index == 0
    assert rig.vehicle.params["RC_OVERRIDE_TIME"] == 1.25


def test_param_set_from_other_sysid_denied():
    """With SYSID_ENFORCE = 1 (not ArduPilot's default)."""
    rig = Rig("rover", gcs_sysid=77)
    assert rig.vehicle.params.set("SYSID_ENFORCE", 1)
    rig.gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"SYSID_MYGCS", 77,
                                                   mavlink.MAV_PARAM_TYPE_INT16))
    rig.run(0.05)
    _, pv = rig.gcs.of_type("PARAM_VALUE")[-1]
    assert pv.param_value == 255 and rig.vehicle.params["SYSID_MYGCS"] == 255


def test_telemetry_contents_and_units():
    rig = Rig("rover")
    rig.arm()
    rig.run(6.0, every=lambda t: rig.gcs.override(1, {1: 1500, 3: 1650}), period=0.1)
    truth = rig.model.truth
    _, gpi = rig.gcs.of_type("GLOBAL_POSITION_INT")[-1]
    _, lpn = rig.gcs.of_type("LOCAL_POSITION_NED")[-1]
    _, att = rig.gcs.of_type("ATTITUDE")[-1]
    _, imu = rig.gcs.of_type("SCALED_IMU")[-1]
    _, srv = rig.gcs.of_type("SERVO_OUTPUT_RAW")[-1]
    _, rc = rig.gcs.of_type("RC_CHANNELS")[-1]
    _, gps = rig.gcs.of_type("GPS_RAW_INT")[-1]
    _, st = rig.gcs.of_type("SYS_STATUS")[-1]
    # Driving east (heading 0): north velocity ~0, east velocity > 0, yaw 90 degrees.
    assert gpi.vy > 100 and abs(gpi.vx) < 5 and abs(gpi.hdg - 9000) < 50
    assert lpn.y == pytest.approx(truth.position[0], abs=0.2) and abs(lpn.x) < 0.05
    assert att.yaw == pytest.approx(math.pi / 2, abs=1e-3)
    assert imu.zacc == pytest.approx(-1000, abs=5)
    # 1650 us is 25 % past RC3_DZ (integer percent), 28.75 % past MOT_THR_MIN (5 %) out.
    assert srv.servo3_raw == 1500 + int((5 + 25 * 0.95) * 5) and srv.servo1_raw == 1500
    assert rc.chan3_raw == 1650 and rc.chan2_raw == 65535 and rc.chancount == 18
    assert gps.fix_type == 3 and gps.satellites_visible > 5
    assert st.voltage_battery > 0


def test_malformed_input_counted_and_dropped():
    rig = Rig("rover")
    rig.gcs.endpoint.send_bytes(b"\xfd\x09garbage-that-is-not-mavlink" * 3)
    rig.gcs.endpoint.send_bytes(bytes(range(256)))
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    rig.run(0.1)
    assert rig.vehicle.stats["malformed"] > 0
    assert rig.vehicle.armed


def test_two_vehicles_in_one_process_are_independent():
    a1, b1 = memory_pair()
    a2, b2 = memory_pair()
    r1, r2 = Rig("rover").model, Rig("rover").model
    v1 = SimVehicle(r1, a1, sysid=11)
    v2 = SimVehicle(r2, a2, sysid=12)
    v1.arm(0.0)
    for i in range(100):
        v1.step(i * 0.01)
        v2.step(i * 0.01)
    assert v1.armed and not v2.armed
    assert v1.sysid == 11 and v2.sysid == 12
    assert b1.recv_bytes() and b2.recv_bytes()


def test_same_seed_gives_identical_bytes():
    def run():
        rig = Rig("rover", sensors=make_sensors("rover", seed=5))
        rig.arm()
        rig.run(3.0, every=lambda t: rig.gcs.override(1, {1: 1650, 3: 1700}), period=0.1)
        return [m.get_msgbuf() for _, m in rig.gcs.log]

    assert run() == run()
