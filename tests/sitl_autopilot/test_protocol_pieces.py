"""Protocol pieces of the autopilot emulation, without a vehicle model."""

from __future__ import annotations

import math

import numpy as np
import pytest
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import memory_pair
from sitl.autopilot.guided import (
    ACC_IGNORE,
    POS_IGNORE,
    YAW_IGNORE,
    YAW_RATE_IGNORE,
    GuidedController,
    GuidedTarget,
    SubMode,
    heading_to_ned_yaw,
    ned_yaw_to_heading,
    target_from_local_ned,
)
from sitl.autopilot.modes import mode_name, mode_number
from sitl.autopilot.params import COMMON_PARAMS, ROVER_PARAMS, ParamSpec, ParamStore
from sitl.autopilot.rc import RcOverrides
from sitl.autopilot.streams import StreamScheduler

ATT = mavlink.MAVLINK_MSG_ID_ATTITUDE
GPI = mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT


def _count(s: StreamScheduler, msgid: int, duration: float, dt: float = 0.001) -> int:
    n = 0
    for i in range(int(round(duration / dt))):
        n += s.due(i * dt).count(msgid)
    return n


def test_stream_rates_and_set_message_interval():
    s = StreamScheduler({ATT: 10.0, GPI: 0.0})
    assert _count(s, ATT, 2.0) == 20
    assert s.set_interval(ATT, 20_000)  # 50 Hz
    assert s.message_interval_us(ATT) == 20_000
    assert _count(s, ATT, 2.0) == 100
    assert s.set_interval(ATT, -1)
    assert _count(s, ATT, 1.0) == 0 and s.message_interval_us(ATT) == -1
    assert s.set_interval(ATT, 0)  # back to the default
    assert s.rate_hz(ATT) == pytest.approx(10.0)
    assert not s.set_interval(9999, 1000)
    assert s.message_interval_us(9999) == 0


def test_stream_rate_holds_with_coarse_steps():
    s = StreamScheduler({ATT: 30.0})
    assert abs(_count(s, ATT, 10.0, dt=0.007) - 300) <= 1


def test_request_data_stream_groups():
    s = StreamScheduler({ATT: 10.0, GPI: 0.0, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: 0.0})
    assert s.request_data_stream(mavlink.MAV_DATA_STREAM_POSITION, 4, True)
    assert s.rate_hz(GPI) == 4.0
    assert s.rate_hz(mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED) == 4.0
    assert s.request_data_stream(mavlink.MAV_DATA_STREAM_ALL, 0, False)
    assert s.rate_hz(GPI) == 0.0 and s.rate_hz(ATT) == 0.0
    assert not s.request_data_stream(99, 1, True)


def test_param_store_set_bounds_and_types():
    store = ParamStore(COMMON_PARAMS + ROVER_PARAMS, {"SYSID_THISMAV": 7})
    assert store["SYSID_THISMAV"] == 7
    assert store.set("RC_OVERRIDE_TIME", 1.5) and store["RC_OVERRIDE_TIME"] == 1.5
    assert not store.set("RC_OVERRIDE_TIME", 1e6)
    assert not store.set("NO_SUCH_PARAM", 1)
    assert not store.set("WP_SPEED", float("nan"))
    assert store.set("SYSID_MYGCS", 200.4) and store["SYSID_MYGCS"] == 200
    msg = store.param_value_message("SYSID_MYGCS")
    assert msg.param_count == len(store) and msg.param_index == store.index_of("SYSID_MYGCS")
    with pytest.raises(ValueError):
        ParamStore(COMMON_PARAMS, {"SYSID_THISMAV": 0})
    with pytest.raises(ValueError):
        ParamSpec("A_NAME_LONGER_THAN_16", 0)


def test_rc_override_semantics():
    rc = RcOverrides()
    timeout = 3.0
    rc.apply([1600, 1700, 1800, 1900, 65535, 65535, 65535, 65535] + [0] * 10, 0.0)
    assert rc.value(1, 0.1, timeout) == 1600 and rc.value(4, 0.1, timeout) == 1900
    # 65535 leaves a channel as it is; 0 releases channels 1-8.
    rc.apply([65535, 0, 1550, 65535, 65535, 65535, 65535, 65535] + [0] * 10, 1.0)
    assert rc.value(1, 1.1, timeout) == 1600
    assert not rc.is_overridden(2, 1.1, timeout) and rc.value(2, 1.1, timeout) == 1500
    assert rc.value(3, 1.1, timeout) == 1550
    # Extension channels: 0 and 65535 leave, 65534 releases.
    ext = [65535] * 8 + [1234, 0, 65535, 1111] + [0] * 6
    rc.apply(ext, 1.0)
    assert rc.value(9, 1.1, timeout) == 1234 and rc.value(12, 1.1, timeout) == 1111
    assert not rc.is_overridden(10, 1.1, timeout)
    rc.apply([65535] * 8 + [65534, 0, 0, 0] + [0] * 6, 1.2)
    assert not rc.is_overridden(9, 1.3, timeout) and rc.is_overridden(12, 1.3, timeout)
    # Per-channel timeout: channel 1 was last set at t=0, channel 3 at t=1.
    assert not rc.is_overridden(1, 3.5, timeout) and rc.is_overridden(3, 3.5, timeout)
    assert not rc.check_timeout(3.5, timeout)
    assert rc.check_timeout(4.3, timeout)
    assert not rc.check_timeout(4.4, timeout)
    # -1 never times out, 0 disables overrides.
    rc.apply([1700] + [65535] * 7 + [0] * 10, 10.0)
    assert rc.is_overridden(1, 1e6, -1) and not rc.is_overridden(1, 10.0, 0)


def test_rc_out_of_range_is_clamped_and_counted():
    rc = RcOverrides()
    rc.apply([5000] + [65535] * 7, 0.0)
    assert rc.value(1, 0.0, 3.0) == 2200 and rc.out_of_range == 1


def _spt(mask, frame=mavlink.MAV_FRAME_LOCAL_NED, **kw):
    f = {"x": 0.0, "y": 0.0, "z": 0.0, "vx": 0.0, "vy": 0.0, "vz": 0.0, "afx": 0.0, "afy": 0.0,
         "afz": 0.0, "yaw": 0.0, "yaw_rate": 0.0}
    f.update(kw)
    return mavlink.MAVLink_set_position_target_local_ned_message(
        0, 1, 1, frame, mask, f["x"], f["y"], f["z"], f["vx"], f["vy"], f["vz"], f["afx"],
        f["afy"], f["afz"], f["yaw"], f["yaw_rate"])


def test_guided_target_decoding():
    here = np.zeros(3)
    vel_only = POS_IGNORE | ACC_IGNORE | YAW_IGNORE | YAW_RATE_IGNORE
    t = target_from_local_ned(_spt(vel_only, vx=0.0, vy=1.5), 0.3, here, 5.0)
    assert isinstance(t, GuidedTarget) and t.submode == SubMode.HEADING_AND_SPEED
    assert t.speed == pytest.approx(1.5) and t.heading == pytest.approx(0.0)  # east
    t = target_from_local_ned(_spt(vel_only, vx=30.0), 0.0, here, 5.0)
    assert t.speed == pytest.approx(5.0) and t.heading == pytest.approx(math.pi / 2)
    # Velocity plus yaw: heading from yaw, negative vx drives backwards.
    t = target_from_local_ned(_spt(POS_IGNORE | ACC_IGNORE | YAW_RATE_IGNORE, vx=-1.0,
                                   yaw=math.pi), 0.0, here, 5.0)
    assert t.speed == pytest.approx(-1.0)
    assert abs(abs(t.heading) - math.pi / 2) < 1e-9
    # Velocity plus yaw rate: turn rate (MAVLink's clockwise rate becomes CCW).
    t = target_from_local_ned(_spt(POS_IGNORE | ACC_IGNORE | YAW_IGNORE, vx=1.0,
                                   yaw_rate=0.5), 0.0, here, 5.0)
    assert t.submode == SubMode.TURN_RATE_AND_SPEED and t.turn_rate == pytest.approx(-0.5)
    # Body frame: forward velocity follows the current heading.
    t = target_from_local_ned(_spt(vel_only, mavlink.MAV_FRAME_BODY_NED, vx=2.0), 1.0, here,
                              5.0)
    assert t.heading == pytest.approx(1.0)
    # Position target, and refusals.
    t = target_from_local_ned(_spt(ACC_IGNORE | YAW_IGNORE | YAW_RATE_IGNORE | (0b111 << 3),
                                   x=10.0, y=5.0), 0.0, here, 2.0)
    assert t.submode == SubMode.WP and t.position == (5.0, 10.0)
    assert isinstance(target_from_local_ned(_spt(POS_IGNORE | YAW_IGNORE, vx=1.0), 0, here, 5),
                      str)
    assert isinstance(target_from_local_ned(_spt(vel_only, frame=6, vx=1.0), 0, here, 5), str)
    assert isinstance(target_from_local_ned(_spt(vel_only, vx=float("nan")), 0, here, 5), str)


def test_guided_timeout_and_controller_signs():
    g = GuidedController()
    g.set_target(GuidedTarget(SubMode.HEADING_AND_SPEED, speed=2.0, heading=0.5), 10.0)
    assert not g.check_timeout(12.9)
    assert g.check_timeout(13.1) and g.target.submode == SubMode.STOP
    assert not g.check_timeout(14.0)
    # Target to the left (CCW) steers left (negative), going forwards.
    assert g.steering_to_heading(0.3, 0.0, 1.0) < 0
    assert g.steering_to_heading(-0.3, 0.0, 1.0) > 0
    assert g.steering_to_heading(0.3, 0.0, -1.0) > 0
    assert g.speed_control(2.0, 0.0, 0.01) > 0
    assert g.speed_control(0.0, 3.0, 0.01) < 0  # brakes
    assert g.speed_control(0.0, 0.0, 0.01) == 0.0


def test_angle_conventions_and_modes():
    assert heading_to_ned_yaw(0.0) == pytest.approx(math.pi / 2)  # east
    assert heading_to_ned_yaw(math.pi / 2) == pytest.approx(0.0)  # north
    assert ned_yaw_to_heading(heading_to_ned_yaw(2.0)) == pytest.approx(2.0)
    assert mode_name("rover", 15) == "GUIDED" and mode_number("rover", "hold") == 4
    assert mode_name("heli", 0) == "STABILIZE" and mode_number("heli", "acro") == 1


def test_memory_pair_carries_bytes_and_bounds_backlog():
    a, b = memory_pair(max_queue=3)
    for i in range(5):
        a.send_bytes(bytes([i]))
    assert b.recv_bytes() == [b"\x02", b"\x03", b"\x04"] and b.overflow == 2
    assert b.recv_bytes() == []
    b.close()
    a.send_bytes(b"x")
    assert b.recv_bytes() == []


def test_the_autopilots_geodetic_frame_matches_pymap3d():
    import pymap3d

    from sitl.autopilot.vehicle import GeoFrame

    origin = (47.3977, 8.5456, 488.0)
    geo = GeoFrame(*origin)
    rng = np.random.default_rng(0)
    for e, n, u in rng.uniform(-5000, 5000, (200, 3)):
        lat, lon, alt = geo.to_geodetic(e, n, u / 10)
        ref = pymap3d.enu2geodetic(e, n, u / 10, *origin)
        assert lat == pytest.approx(ref[0], abs=1e-10)
        assert lon == pytest.approx(ref[1], abs=1e-10)
        assert alt == pytest.approx(ref[2], abs=1e-4)


def test_frames_carry_consecutive_sequence_numbers():
    """As an autopilot's do: a ground station counts link loss from the gaps (MAVProxy's
    "link" statistics), so the sequence advances by one per frame and wraps at 256."""
    from ap_helpers import Rig

    rig = Rig("rover")
    rig.gcs.command(rig.sysid, mavlink.MAV_CMD_REQUEST_MESSAGE,
                    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
    rig.run(6.0)
    seqs = [m.get_seq() for _, m in rig.gcs.log]
    assert len(seqs) > 300
    assert all(b == (a + 1) % 256 for a, b in zip(seqs, seqs[1:], strict=False))
    assert rig.vehicle.mav.total_packets_sent == len(seqs)


def test_repeating_an_interval_keeps_the_stream_phase():
    s = StreamScheduler({ATT: 10.0})
    sent = [t for t in (k * 0.02 for k in range(11)) if s.due(t)]
    assert sent == [0.0, pytest.approx(0.1), pytest.approx(0.2)]
    # The same interval again (a companion's periodic request) mid-period: no extra message,
    # the stream stays on its 0.1 s grid.
    assert s.set_interval(ATT, 100_000)
    assert s.due(0.24) == []
    assert s.due(0.3) == [ATT]
    # A new interval restarts the schedule at once.
    assert s.set_interval(ATT, 50_000)
    assert s.due(0.32) == [ATT]
    assert s.due(0.36) == []
    assert s.due(0.37) == [ATT]
