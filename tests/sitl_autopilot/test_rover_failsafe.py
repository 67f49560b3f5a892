"""The emulated Rover's RC input, slew rate, radio failsafe, GUIDED stop and arming, each against
what ArduPilot Rover's source does (file and function in each docstring). The truck is the
E-Maxx set up as configs/ardupilot/rover-emaxx.parm says (RC and SERVO 1000..2000 us,
MOT_THR_MIN 5); a pymavlink ground station at SYSID_MYGCS sends the overrides."""

from __future__ import annotations

import math

import pytest
from ap_helpers import Rig, speeds
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot.guided import ACC_IGNORE, POS_IGNORE, YAW_IGNORE, YAW_RATE_IGNORE

GUIDED, HOLD, MANUAL = 15, 4, 0


def _out(rig: Rig, steer_us: int, thr_us: int, seconds: float = 0.3) -> tuple[int, int]:
    rig.run(seconds, every=lambda t: rig.gcs.override(1, {1: steer_us, 3: thr_us}), period=0.05)
    return rig.vehicle.outputs[1], rig.vehicle.outputs[3]


def _texts(rig: Rig) -> list[tuple[float, str]]:
    return [(t, m.text) for t, m in rig.gcs.of_type("STATUSTEXT")]


def test_manual_input_dead_zone_and_thr_min():
    """Rover/radio.cpp ``Rover::init_rc_in``: 30 us dead zone on steering and throttle;
    libraries/RC_Channel/RC_Channel.cpp ``RC_Channel::pwm_to_angle_dz_trim``: zero within it,
    else scaled from its edge in whole units (centidegrees, percent); Rover/AP_MotorsUGV.cpp
    ``get_scaled_throttle``: a non-zero throttle starts at MOT_THR_MIN;
    libraries/SRV_Channel/SRV_Channel.cpp ``pwm_from_angle``: truncated toward trim."""
    rig = Rig("rover")
    assert rig.vehicle.params["RC1_DZ"] == 30 and rig.vehicle.params["RC3_DZ"] == 30
    assert rig.vehicle.params["MOT_THR_MIN"] == 5 and rig.vehicle.params["MOT_SLEWRATE"] == 1000
    rig.arm()
    assert _out(rig, 1530, 1530) == (1500, 1500)  # both inside the dead zones
    assert _out(rig, 1470, 1534) == (1500, 1500)  # 4 us past RC3_DZ is 0 whole percent
    # 1 us past RC1_DZ: 4500 * 1 / 470 = 9 cd, one pulse step out; 5 us past RC3_DZ: 1 %, which
    # MOT_THR_MIN moves to 5.95 % of the ESC's 500 us.
    assert _out(rig, 1531, 1535) == (1501, 1500 + int((5 + 0.95) * 5))
    assert _out(rig, 1000, 1500) == (1000, 1500)  # full left, throttle back in the dead zone
    steer, _ = _out(rig, 1700, 1500)
    assert steer == 1500 + int(4500 * 170 // 470 * 500 / 4500)  # compressed by the dead zone


def test_throttle_slew_rate():
    """Rover/AP_MotorsUGV.cpp ``get_slew_limited_throttle`` / ``slew_limit_throttle``: the
    throttle moves at most MOT_SLEWRATE (ArduPilot's default 100 %/s; the set-up truck's 1000)
    of the range per second; 0 disables it."""
    rig = Rig("rover", params={"MOT_SLEWRATE": 100})
    assert rig.vehicle.params.spec("MOT_SLEWRATE").default == 100
    rig.arm()
    ramp = []
    rig.run(1.4, every=lambda t: (rig.gcs.override(1, {3: 2000}),
                                  ramp.append(rig.vehicle.rover.motors.throttle_prev)),
            period=0.1)
    steps = [b - a for a, b in zip(ramp, ramp[1:], strict=False) if 0 < b < 100]
    assert len(steps) >= 8 and all(d == pytest.approx(10.0, abs=1e-6) for d in steps)
    assert rig.vehicle.outputs[3] == 2000
    fast = Rig("rover", params={"MOT_SLEWRATE": 0})
    fast.arm()
    assert _out(fast, 1500, 2000, 0.05)[1] == 2000


def test_radio_failsafe_after_half_a_second_then_hold_after_fs_timeout():
    """Rover/radio.cpp ``Rover::radio_failsafe_check``: the condition holds 0.5 s after the last
    new RC input (RC_Channels.cpp ``read_input``: a new override); Rover/mode.cpp
    ``Mode::get_pilot_input``: meanwhile steering and throttle are zero; Rover/failsafe.cpp
    ``Rover::failsafe_trigger``: after FS_TIMEOUT (1.5 s) "Radio Failsafe", the overrides
    cleared, FS_ACTION 2 = HOLD (Rover/mode_hold.cpp ``ModeHold::update``: throttle 0); new
    input clears it ("Radio Failsafe Cleared") and the mode stays HOLD."""
    rig = Rig("rover")
    rig.arm()
    rig.run(3.0, every=lambda t: rig.gcs.override(1, {1: 1500, 3: 1800}), period=0.05)
    last = rig.vehicle.rc.last_accept_time
    v = rig.vehicle
    assert v.outputs[3] > 1750 and v.model.truth.speed > 3.0
    rig.run(0.45)
    before = v.outputs[3]
    assert not v.rover.failsafe.active and before > 1750  # the last input still drives
    rig.run(0.1)
    assert v.rover.failsafe.active and v.mode == MANUAL and v.outputs[3] < before  # ramps to 0
    rig.run(1.7)
    fs = [t for t, text in _texts(rig) if text == "Radio Failsafe"]
    assert len(fs) == 1 and fs[0] == pytest.approx(last + 0.5 + 1.5, abs=0.05)
    assert v.mode == HOLD and v.outputs[3] == 1500 and not v.rc.any_active(rig.t, 3.0)
    rig.run(2.0)
    assert abs(v.model.truth.speed) < 0.05
    _, hb = rig.gcs.of_type("HEARTBEAT")[-1]
    assert hb.custom_mode == HOLD and hb.system_status == mavlink.MAV_STATE_CRITICAL
    rig.run(0.3, every=lambda t: rig.gcs.override(1, {3: 1800}), period=0.05)
    assert "Radio Failsafe Cleared" in [text for _, text in _texts(rig)]
    assert v.mode == HOLD and v.outputs[3] == 1500 and not v.override_failsafe


@pytest.mark.parametrize(("action", "mode", "armed"), [(0, MANUAL, True), (5, MANUAL, False)],
                         ids=["nothing", "terminate"])
def test_fs_action_nothing_and_terminate(action, mode, armed):
    """Rover/failsafe.cpp ``Rover::failsafe_trigger``: FS_ACTION 0 does nothing (the pilot input
    stays zero while the condition holds), 5 disarms."""
    rig = Rig("rover", params={"FS_ACTION": action})
    rig.arm()
    rig.run(1.0, every=lambda t: rig.gcs.override(1, {3: 1800}), period=0.05)
    rig.run(2.5)
    assert "Radio Failsafe" in [text for _, text in _texts(rig)]
    assert rig.vehicle.mode == mode and rig.vehicle.armed is armed
    assert rig.vehicle.outputs[3] == 1500


def test_without_the_radio_failsafe_the_last_throttle_stays():
    """FS_THR_ENABLE 0 (Rover/radio.cpp ``radio_failsafe_check`` returns at once): with no RC
    receiver, RC_Channel.cpp ``RC_Channel::update`` leaves a lapsed channel's control input as
    it was, so the last override's throttle goes on past RC_OVERRIDE_TIME. Why the companion
    wants FS_THR_ENABLE on (companion/daemons/autopilot_params.py)."""
    rig = Rig("rover", params={"FS_THR_ENABLE": 0})
    rig.arm()
    rig.run(2.0, every=lambda t: rig.gcs.override(1, {3: 1650}), period=0.05)
    rig.run(5.0)
    assert rig.vehicle.mode == MANUAL and rig.vehicle.outputs[3] > 1600
    assert rig.model.truth.speed > 1.0
    assert not [text for _, text in _texts(rig) if "Failsafe" in text]


def test_guided_without_rc_is_held_once_then_drives_and_stops_after_3_s():
    """No RC at all: Rover/failsafe.cpp ``failsafe_trigger`` holds the rover once FS_TIMEOUT
    after boot (the throttle input is 0 < FS_THR_VALUE), then ``failsafe.triggered`` keeps it
    from acting again, so GUIDED set afterwards drives; Rover/mode_guided.cpp
    ``ModeGuided::update``: 3 s after the last target "target not received last 3secs,
    stopping" and a stop (there is no GUID_TIMEOUT parameter)."""
    rig = Rig("rover")
    rig.arm()
    rig.set_mode(GUIDED)
    rig.run(1.6)
    assert rig.vehicle.mode == HOLD
    rig.set_mode(GUIDED)
    mask = POS_IGNORE | ACC_IGNORE | YAW_IGNORE | YAW_RATE_IGNORE

    def target(t: float) -> None:
        rig.gcs.send(mavlink.MAVLink_set_position_target_local_ned_message(
            int(t * 1000), 1, 1, mavlink.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, 0.0, 1.5, 0, 0, 0,
            0, 0, 0))

    rig.run(6.0, every=target, period=0.2)
    last = rig.vehicle.guided.target_time
    assert rig.vehicle.mode == GUIDED and rig.model.truth.speed > 1.2
    rig.run(5.0)
    stops = [t for t, text in _texts(rig) if text == "target not received last 3secs, stopping"]
    assert len(stops) == 1 and stops[0] == pytest.approx(last + 3.0, abs=0.05)
    t, v = speeds(rig.gcs, since=last + 4.5)
    assert (v < 0.05).all()
    assert "GUID_TIMEOUT" not in rig.vehicle.params


def test_rc_calibration_prearm_check():
    """Rover/AP_Arming_Rover.cpp ``AP_Arming_Rover::rc_calibration_checks``: a steering or
    throttle RCn_MAX below 1700 (or RCn_MIN above 1300) refuses arming, unless ARMING_CHECK
    leaves out the RC checks."""
    rig = Rig("rover", params={"RC3_MAX": 1600})
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    rig.run(0.05)
    assert not rig.vehicle.armed
    assert "PreArm: Throttle radio max too low" in [text for _, text in _texts(rig)]
    assert rig.vehicle.params.set("ARMING_CHECK", 0)
    rig.arm()
    assert math.isclose(rig.vehicle.params["RC3_MAX"], 1600)
