"""What a ground station finds on connecting, as on ArduPilot: MAVLink FTP answered (NAKs, no
files), SYS_STATUS fence and pre-arm bits, ARMING_CHECK, the mission protocol (home as item 0),
SYSTEM_TIME. Lockstep, with the pymavlink "GCS" of ap_helpers."""

from __future__ import annotations

import struct

import pytest
from ap_helpers import ORIGIN, Rig, make_sensors
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import ftp
from sitl.tlog import DEFAULT_EPOCH_S

GCS_COMPID = 190  # ap_helpers.Gcs
HEADER = struct.Struct("<HBBBBBxI")
GEOFENCE = mavlink.MAV_SYS_STATUS_GEOFENCE
PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK


def _ftp_request(rig: Rig, opcode: int, seq: int = 7, session: int = 0, data: bytes = b"",
                 target: int = 1) -> list:
    """Send one FTP request; the FILE_TRANSFER_PROTOCOL replies that came back."""
    payload = HEADER.pack(seq, session, opcode, len(data), 0, 0, 0) + data
    since = rig.t
    rig.gcs.send(mavlink.MAVLink_file_transfer_protocol_message(
        0, target, 1, list(payload.ljust(251, b"\x00"))))
    rig.run(0.05)
    return [m for _, m in rig.gcs.of_type("FILE_TRANSFER_PROTOCOL", since)]


def _header(msg) -> tuple:
    """(seq, session, opcode, size, req_opcode, burst_complete, offset, data[0])."""
    raw = bytes(msg.payload)
    return HEADER.unpack_from(raw) + (raw[HEADER.size],)


def test_ftp_open_of_the_param_file_is_naked_file_not_found():
    rig = Rig("rover")
    name = b"@PARAM/param.pck?withdefaults=1"  # what MAVProxy opens first
    replies = _ftp_request(rig, mavlink.MAV_FTP_OPCODE_OPENFILERO, seq=41, session=3,
                           data=name + b"\x00")
    assert len(replies) == 1
    reply = replies[0]
    assert (reply.target_network, reply.target_system, reply.target_component) == \
        (0, 255, GCS_COMPID)
    assert _header(reply) == (42, 3, mavlink.MAV_FTP_OPCODE_NAK, 1,
                              mavlink.MAV_FTP_OPCODE_OPENFILERO, 0, 0,
                              mavlink.MAV_FTP_ERR_FILENOTFOUND)
    assert reply.get_srcSystem() == 1 and reply.get_srcComponent() == 1
    # A re-sent request (same seq) gets the same answer.
    again = _ftp_request(rig, mavlink.MAV_FTP_OPCODE_OPENFILERO, seq=41, session=3,
                         data=name + b"\x00")
    assert [_header(m) for m in again] == [_header(reply)]


@pytest.mark.parametrize(("opcode", "data", "answer", "error"), [
    (mavlink.MAV_FTP_OPCODE_NONE, b"", mavlink.MAV_FTP_OPCODE_ACK, 0),
    (mavlink.MAV_FTP_OPCODE_RESETSESSION, b"", mavlink.MAV_FTP_OPCODE_ACK, 0),
    (mavlink.MAV_FTP_OPCODE_TERMINATESESSION, b"", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_INVALIDSESSION),
    (mavlink.MAV_FTP_OPCODE_READFILE, b"", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_INVALIDSESSION),
    (mavlink.MAV_FTP_OPCODE_BURSTREADFILE, b"", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_INVALIDSESSION),
    (mavlink.MAV_FTP_OPCODE_LISTDIRECTORY, b"/\x00", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_EOF),
    (mavlink.MAV_FTP_OPCODE_LISTDIRECTORY, b"@SYS\x00", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_FILENOTFOUND),
    (mavlink.MAV_FTP_OPCODE_CALCFILECRC, b"x.bin\x00", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_FILENOTFOUND),
    (mavlink.MAV_FTP_OPCODE_CREATEFILE, b"x.bin\x00", mavlink.MAV_FTP_OPCODE_NAK,
     mavlink.MAV_FTP_ERR_FILEPROTECTED),
    (42, b"", mavlink.MAV_FTP_OPCODE_NAK, mavlink.MAV_FTP_ERR_UNKNOWNCOMMAND),
])
def test_ftp_other_opcodes_get_the_fitting_answer(opcode, data, answer, error):
    rig = Rig("rover")
    (reply,) = _ftp_request(rig, opcode, seq=65535, data=data)
    seq, _, got, size, req, _, _, first = _header(reply)
    assert (seq, got, req) == (0, answer, opcode)  # seq wraps at 16 bits
    assert (size, first) == ((1, error) if answer == mavlink.MAV_FTP_OPCODE_NAK else (0, 0))


def test_ftp_oversized_request_acks_and_naks_from_the_client_and_other_targets():
    rig = Rig("rover")
    payload = bytearray(HEADER.pack(1, 0, mavlink.MAV_FTP_OPCODE_OPENFILERO, 240, 0, 0, 0))
    assert ftp.nak_error(mavlink.MAV_FTP_OPCODE_OPENFILERO, 240, b"") == \
        mavlink.MAV_FTP_ERR_INVALIDDATASIZE
    assert ftp.reply_payload(bytes(payload))[4:6] == bytes((1, 4))
    assert _ftp_request(rig, mavlink.MAV_FTP_OPCODE_ACK) == []
    assert _ftp_request(rig, mavlink.MAV_FTP_OPCODE_NAK) == []
    before = rig.vehicle.stats["ignored_target"]
    assert _ftp_request(rig, mavlink.MAV_FTP_OPCODE_OPENFILERO, target=9, data=b"a\x00") == []
    assert rig.vehicle.stats["ignored_target"] == before + 1
    assert _ftp_request(rig, mavlink.MAV_FTP_OPCODE_NONE, target=0)  # broadcast: answered


def test_autopilot_version_does_not_claim_ftp():
    rig = Rig("rover")
    rig.gcs.command(1, mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES, 1)
    rig.run(0.05)
    (_, version), = rig.gcs.of_type("AUTOPILOT_VERSION")
    assert not version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_FTP
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2


def _sys_status(rig: Rig):
    return rig.gcs.of_type("SYS_STATUS")[-1][1]


def test_sys_status_geofence_healthy_without_a_fence_and_prearm_bits():
    rig = Rig("rover")
    rig.run(1.1)
    st = _sys_status(rig)
    assert st.onboard_control_sensors_health & GEOFENCE
    assert not st.onboard_control_sensors_present & GEOFENCE
    assert not st.onboard_control_sensors_enabled & GEOFENCE
    for field in ("present", "enabled", "health"):
        assert getattr(st, f"onboard_control_sensors_{field}") & PREARM, field
    # The simulated sensors' bits are unchanged: present, enabled and healthy alike.
    sensors = st.onboard_control_sensors_present & ~PREARM
    assert st.onboard_control_sensors_enabled & ~PREARM == sensors
    assert st.onboard_control_sensors_health & ~(PREARM | GEOFENCE) == sensors


def test_prearm_health_follows_whether_the_heli_would_arm():
    rig = Rig("heli")
    throttle_up = {3: 1700}  # collective above mid-stick + THR_DZ: "Collective too high"
    rig.run(1.1, every=lambda t: rig.gcs.override(1, throttle_up))
    assert not _sys_status(rig).onboard_control_sensors_health & PREARM
    assert _sys_status(rig).onboard_control_sensors_enabled & PREARM
    rig.run(1.1, every=lambda t: rig.gcs.override(1, {3: 1000, 8: 1000}))
    assert _sys_status(rig).onboard_control_sensors_health & PREARM
    rig.arm()
    rig.run(1.1, every=lambda t: rig.gcs.override(1, throttle_up))
    assert _sys_status(rig).onboard_control_sensors_health & PREARM  # armed: healthy


def test_arming_check_parameter_and_prearm_disabled_by_it():
    rig = Rig("rover")
    assert rig.vehicle.params["ARMING_CHECK"] == 1
    spec = rig.vehicle.params.spec("ARMING_CHECK")
    assert spec.ptype == mavlink.MAV_PARAM_TYPE_INT32 and spec.minimum == 0
    assert not rig.vehicle.params.set("ARMING_CHECK", -1)
    rig.gcs.send(mavlink.MAVLink_param_request_read_message(1, 1, b"ARMING_CHECK", -1))
    rig.run(0.05)
    (_, pv), = rig.gcs.of_type("PARAM_VALUE")
    assert pv.param_id == "ARMING_CHECK" and pv.param_value == 1.0
    rig.gcs.send(mavlink.MAVLink_param_set_message(1, 1, b"ARMING_CHECK", 0,
                                                   mavlink.MAV_PARAM_TYPE_INT32))
    since = rig.t
    rig.run(1.1)
    st = rig.gcs.of_type("SYS_STATUS", since)[-1][1]
    assert st.onboard_control_sensors_present & PREARM
    assert not st.onboard_control_sensors_enabled & PREARM
    assert not st.onboard_control_sensors_health & PREARM


@pytest.mark.parametrize(("checks", "refused"), [(1, True), (1 << 6, True), (1 << 3, False),
                                                 (0, False)])
def test_arming_check_rc_bit_decides_the_throttle_refusal(checks, refused):
    """ArduPilot's check_enabled: ARMING_CHECK 1 (all) or with bit 6 (RC) refuses to arm the
    heli with the collective above mid-stick plus THR_DZ (AP_Arming_Copter::arm_checks,
    "Collective too high"); without that bit (or 0) it arms."""
    rig = Rig("heli")
    assert rig.vehicle.params.set("ARMING_CHECK", checks)
    rig.run(0.2, every=lambda t: rig.gcs.override(1, {3: 1700, 8: 1000}))
    ok, reason = rig.vehicle.arm(rig.t)
    assert ok is (not refused) and rig.vehicle.armed is (not refused)
    assert reason == ("Collective too high" if refused else "")


def _mission_replies(rig: Rig, msg) -> list:
    since = rig.t
    rig.gcs.send(msg)
    rig.run(0.05)
    kinds = {"MISSION_COUNT", "MISSION_ITEM_INT", "MISSION_ITEM", "MISSION_ACK"}
    return [m for t, m in rig.gcs.log if t >= since and m.get_type() in kinds]


@pytest.mark.parametrize(("mission_type", "count"), [
    (mavlink.MAV_MISSION_TYPE_MISSION, 1), (mavlink.MAV_MISSION_TYPE_FENCE, 0),
    (mavlink.MAV_MISSION_TYPE_RALLY, 0)])
def test_mission_request_list_counts(mission_type, count):
    rig = Rig("rover")
    (reply,) = _mission_replies(rig, mavlink.MAVLink_mission_request_list_message(
        1, 1, mission_type))
    assert reply.get_type() == "MISSION_COUNT"
    assert (reply.count, reply.mission_type) == (count, mission_type)
    assert (reply.target_system, reply.target_component) == (255, GCS_COMPID)


def test_mission_item_0_is_home():
    rig = Rig("rover")
    (item,) = _mission_replies(rig, mavlink.MAVLink_mission_request_int_message(
        1, 1, 0, mavlink.MAV_MISSION_TYPE_MISSION))
    assert item.get_type() == "MISSION_ITEM_INT"
    assert (item.seq, item.frame, item.command) == \
        (0, mavlink.MAV_FRAME_GLOBAL, mavlink.MAV_CMD_NAV_WAYPOINT)
    assert (item.current, item.autocontinue, item.mission_type) == (0, 1, 0)
    assert (item.target_system, item.target_component) == (255, GCS_COMPID)
    assert item.x == pytest.approx(ORIGIN[0] * 1e7, abs=2)
    assert item.y == pytest.approx(ORIGIN[1] * 1e7, abs=2)
    assert item.z == pytest.approx(ORIGIN[2], abs=0.01)
    (old,) = _mission_replies(rig, mavlink.MAVLink_mission_request_message(
        1, 1, 0, mavlink.MAV_MISSION_TYPE_MISSION))
    assert old.get_type() == "MISSION_ITEM" and old.x == pytest.approx(ORIGIN[0], abs=1e-5)


def test_mission_items_out_of_range():
    rig = Rig("rover")
    replies = _mission_replies(rig, mavlink.MAVLink_mission_request_int_message(
        1, 1, 1, mavlink.MAV_MISSION_TYPE_MISSION))
    # ArduPilot (MissionItemProtocol_Waypoints::get_item): the real count, then an error.
    assert [m.get_type() for m in replies] == ["MISSION_COUNT", "MISSION_ACK"]
    assert replies[0].count == 1 and replies[1].type == mavlink.MAV_MISSION_ERROR
    for kind in (mavlink.MAV_MISSION_TYPE_FENCE, mavlink.MAV_MISSION_TYPE_RALLY):
        (ack,) = _mission_replies(rig, mavlink.MAVLink_mission_request_int_message(
            1, 1, 0, kind))
        assert (ack.get_type(), ack.type, ack.mission_type) == \
            ("MISSION_ACK", mavlink.MAV_MISSION_INVALID_SEQUENCE, kind)


def test_mission_upload_refused_clear_accepted_other_target_ignored():
    rig = Rig("rover")
    for kind in (mavlink.MAV_MISSION_TYPE_MISSION, mavlink.MAV_MISSION_TYPE_FENCE):
        (ack,) = _mission_replies(rig, mavlink.MAVLink_mission_count_message(1, 1, 3, kind))
        assert (ack.type, ack.mission_type) == (mavlink.MAV_MISSION_UNSUPPORTED, kind)
    (ack,) = _mission_replies(rig, mavlink.MAVLink_mission_clear_all_message(1, 1, 0))
    assert ack.type == mavlink.MAV_MISSION_ACCEPTED
    assert _mission_replies(rig, mavlink.MAVLink_mission_request_list_message(9, 1, 0)) == []


def test_system_time_streams_at_1hz_from_the_gps_epoch():
    rig = Rig("rover")
    rig.run(5.0)
    rows = rig.gcs.of_type("SYSTEM_TIME")
    assert len(rows) in (5, 6)
    for t, m in rows:  # (the boot step's frames are polled one step later)
        assert t - 0.011 < m.time_boot_ms / 1000 <= t
        assert m.time_unix_usec == pytest.approx(DEFAULT_EPOCH_S * 1e6 + m.time_boot_ms * 1e3,
                                                 abs=1000)
    assert rig.vehicle.streams.request_data_stream(mavlink.MAV_DATA_STREAM_EXTRA3, 4, True)
    assert rig.vehicle.streams.rate_hz(mavlink.MAVLINK_MSG_ID_SYSTEM_TIME) == 4.0


def test_system_time_is_zero_until_a_gps_fix_then_runs_on():
    sensors = make_sensors("rover")
    sensors["gps"].inject_loss(3.0, 0.0)
    epoch = 1_800_000_000.0
    rig = Rig("rover", sensors=sensors, gps_epoch_s=epoch)
    rig.run(6.0)
    rows = rig.gcs.of_type("SYSTEM_TIME")
    before = [m.time_unix_usec for t, m in rows if t < 2.9]
    after = [(t, m.time_unix_usec) for t, m in rows if t > 3.5]
    assert before and set(before) == {0}
    assert after and all(us == round((epoch + t) * 1e6) for t, us in after)
    sensors["gps"].inject_loss(10.0, rig.t)  # the RTC, once set, keeps running
    since = rig.t
    rig.run(2.0)
    assert all(m.time_unix_usec > 0 for _, m in rig.gcs.of_type("SYSTEM_TIME", since))
