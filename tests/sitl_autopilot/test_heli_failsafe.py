"""The emulated TradHeli's servo passthrough, radio failsafe and RSC, each against what
ArduCopter's source does (file and function in each docstring). The heli is the Maxi Joker set
up as configs/ardupilot/heli-maxi-joker.parm says (SERVO1-4/8_FUNCTION RCIN passthrough, RC and
SERVO 1000..2000 us, RC8_OPTION 32); the in-flight cases run on a model whose ground contact the
test sets (the land detector's input)."""

from __future__ import annotations

import numpy as np
from ap_helpers import RecordingHeli, Rig
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair

#: the companion on the pad: swash at minimum collective, tail centred, ESC idle
PAD = {1: 1000, 2: 1000, 3: 1000, 4: 1500, 8: 1000}
#: in flight: hover swash, tail, ESC at flight throttle (interlock on)
FLYING = {1: 1533, 2: 1533, 3: 1533, 4: 1520, 8: 1900}
RTL, LAND, STABILIZE = 6, 9, 0


class _Air:
    """A SimVehicle on :class:`RecordingHeli` fed overrides through a pymavlink GCS at 50 Hz."""

    def __init__(self, **params: float) -> None:
        a, b = memory_pair()
        self.model = RecordingHeli()
        self.v = SimVehicle(self.model, a, sysid=1, params=params)
        self.mav = mavlink.MAVLink(None, srcSystem=255, srcComponent=190)
        self.b = b
        self.t = 0.0
        self.v.step(0.0)

    def run(self, seconds: float, channels: dict[int, int] | None) -> None:
        for _ in range(int(round(seconds / 0.02))):
            if channels is not None:
                vals = [channels.get(ch, 65535 if ch <= 8 else 0) for ch in range(1, 19)]
                self.b.send_bytes(mavlink.MAVLink_rc_channels_override_message(
                    1, 1, *vals).pack(self.mav))
            self.t = round(self.t + 0.02, 9)
            self.v.step(self.t)
            self.b.recv_bytes()

    def fly(self) -> None:
        """Arm on the pad, interlock on, lift off (the model leaves the ground)."""
        self.run(0.2, PAD)
        assert self.v.arm(self.t)[0]
        self.run(0.5, FLYING)
        self.model.truth.on_ground = False
        self.model.truth.position = np.array([0.0, 0.0, 10.0])
        self.run(0.5, FLYING)

    def texts(self) -> list[str]:
        return [t for _, _, t in self.v.statustexts]

    def out(self, *channels: int) -> list[int]:
        return [self.v.outputs[c] for c in channels]


def test_passthrough_is_not_gated_by_arming():
    """libraries/SRV_Channel/SRV_Channel_aux.cpp ``SRV_Channel::output_ch``: a k_rcin1..16
    output writes its input's ``radio_in`` whatever the arming state: disarmed, the ESC on
    SERVO8_FUNCTION 58 gets the companion's 1900 us (nothing forces it to idle); before any
    input ``radio_in`` is 0 and no pulse is written (the model's own start pulses stay)."""
    air = _Air()
    assert air.out(1, 2, 3, 4, 8) == [1500, 1500, 1500, 1500, 1000]
    air.run(0.2, FLYING)
    assert not air.v.armed
    assert air.out(1, 2, 3, 4, 8) == [1533, 1533, 1533, 1520, 1900]
    assert air.model.pulses[-1][8] == 1900


def test_companion_silent_in_flight_holds_servos_and_enters_rtl():
    """ArduCopter/radio.cpp ``Copter::read_radio``: no new input for
    FS_RADIO_RC_OVERRIDE_TIMEOUT_MS (1 s) while overrides are active sets the radio failsafe;
    libraries/RC_Channel/RC_Channel.cpp ``RC_Channel::update``: without a receiver a lapsed
    override leaves ``radio_in`` as it was, so every RCIN passthrough output holds the last
    pulse (SRV_Channel::output_ch); ArduCopter/events.cpp ``failsafe_radio_on_event``:
    FS_THR_ENABLE 1 in the air is RTL (entered; the servos, on passthrough, do not follow it)."""
    air = _Air()
    air.fly()
    air.run(0.9, None)
    assert "Radio Failsafe" not in air.texts() and air.v.mode == STABILIZE
    air.run(0.2, None)
    assert "Radio Failsafe" in air.texts() and air.v.mode == RTL and air.v.armed
    air.run(5.0, None)  # past RC_OVERRIDE_TIME too: the passthrough still holds
    assert air.out(1, 2, 3, 4, 8) == [1533, 1533, 1533, 1520, 1900]


def test_fs_thr_enable_land_and_disabled():
    """ArduCopter/events.cpp ``failsafe_radio_on_event``: FS_THR_ENABLE 3 is LAND; with 0
    (``Copter::read_radio``: "throttle failsafe not enabled") nothing happens and the servos
    hold."""
    land = _Air(FS_THR_ENABLE=3)
    land.fly()
    land.run(1.2, None)
    assert land.v.mode == LAND and "Radio Failsafe" in land.texts()
    off = _Air(FS_THR_ENABLE=0)
    off.fly()
    off.run(3.0, None)
    assert off.v.mode == STABILIZE and off.v.armed
    assert not [t for t in off.texts() if "Failsafe" in t]
    assert off.out(8) == [1900]


def test_failsafe_on_the_ground_disarms():
    """ArduCopter/events.cpp ``should_disarm_on_failsafe``: landed (or, in STABILIZE/ACRO, the
    throttle-zero flag) the radio failsafe disarms ("Radio Failsafe - Disarming"); the
    passthrough outputs still hold their last pulse (SRV_Channel::output_ch)."""
    air = _Air()
    air.run(0.2, PAD)
    assert air.v.arm(air.t)[0]
    air.run(0.5, PAD)
    air.run(1.2, None)
    assert not air.v.armed and "Radio Failsafe - Disarming" in air.texts()
    assert air.out(3, 8) == [1000, 1000]


def test_low_collective_frames_set_and_clear_the_failsafe():
    """ArduCopter/radio.cpp ``Copter::set_throttle_and_failsafe``: three frames with the
    collective (RCMAP_THROTTLE, 3) below FS_THR_VALUE set the radio failsafe, three good ones
    clear it ("Radio Failsafe Cleared", ``failsafe_radio_off_event``; the mode stays)."""
    air = _Air()
    air.fly()
    air.run(0.04, {**FLYING, 3: 960})
    assert "Radio Failsafe" not in air.texts()
    air.run(0.02, {**FLYING, 3: 960})
    assert "Radio Failsafe" in air.texts() and air.v.mode == RTL
    air.run(0.1, FLYING)
    assert "Radio Failsafe Cleared" in air.texts() and air.v.mode == RTL


def test_scaled_passthrough_trim_with_rc_fs_mask():
    """libraries/SRV_Channel/SRV_Channel_aux.cpp ``SRV_Channel::output_ch``: a k_rcin1..16
    scaled output (140..155) writes ``pwm_from_angle(norm_input_dz * 4500)`` while the input is
    valid (``RC_Channels_Copter::has_valid_input``); in the radio failsafe it goes to
    SERVOn_TRIM when its input's bit is in SERVO_RC_FS_MSK, else holds."""
    air = _Air(SERVO5_FUNCTION=144, SERVO6_FUNCTION=145, SERVO5_TRIM=1450, SERVO6_TRIM=1450,
               SERVO_RC_FS_MSK=1 << 4)
    air.fly()
    air.run(0.2, {**FLYING, 5: 1900, 6: 1900})
    assert air.out(5, 6) == [1900, 1900]
    air.run(1.2, None)
    assert air.v.heli_io.failsafe.radio
    assert air.out(5, 6) == [1450, 1900]


def test_rsc_interlock_idle_and_ramp():
    """libraries/AP_Motors/AP_MotorsHeli_RSC.cpp ``AP_MotorsHeli_RSC::output``: disarmed
    (ROTOR_CONTROL_STOP) the HeliRSC output is 0; armed with the interlock off (IDLE)
    H_RSC_IDLE; with it on (ACTIVE, ArduCopter/heli.cpp ``heli_update_rotor_speed_targets``:
    H_RSC_MODE 2 above 0 on channel 8) the output ramps over H_RSC_RAMP_TIME to H_RSC_SETPOINT
    (``update_rotor_ramp``); the run-up completes after H_RSC_RUNUP_TIME
    (``update_rotor_runup``)."""
    air = _Air(SERVO8_FUNCTION=31, H_RSC_MODE=2, H_RSC_IDLE=10, H_RSC_SETPOINT=70,
               H_RSC_RAMP_TIME=2, H_RSC_RUNUP_TIME=4)
    air.run(0.2, PAD)
    assert air.out(8) == [1000]
    assert air.v.arm(air.t)[0]
    air.run(0.1, PAD)
    assert air.out(8) == [1100]
    air.run(1.0, {**PAD, 8: 1600})
    assert 1350 < air.out(8)[0] < 1450  # half way through the 2 s ramp: 10 + 0.5 x 60 %
    air.run(1.2, {**PAD, 8: 1600})
    assert air.out(8) == [1700] and not air.v.heli_io.rsc.runup_complete
    air.run(2.0, {**PAD, 8: 1600})
    assert air.v.heli_io.rsc.runup_complete
    air.run(0.1, PAD)
    assert air.out(8) == [1100]  # interlock off: back to idle at once (ramp down instant)


def test_default_functions_mix_the_sticks_to_the_swash():
    """ArduPilot's default heli outputs (AP_MotorsHeli_Single::init_outputs: Motor1-3 swash,
    Motor4 tail): libraries/AP_Motors/AP_MotorsHeli_Swash.cpp ``get_servo_out`` puts the
    collective between H_COL_MIN and H_COL_MAX on every servo; ``rc_write_swash`` about the
    servo's trim. Simplified: no attitude controller (the sticks are its outputs)."""
    a, _ = memory_pair()
    v = SimVehicle(RecordingHeli(), a, sysid=1, params={f"SERVO{c}_FUNCTION": f for c, f in
                                                {1: 33, 2: 34, 3: 35, 4: 36, 8: 31}.items()})
    v.step(0.0)
    for pulse, want in ((1000, 1250), (2000, 1750)):
        v.rc.apply([1500, 1500, pulse, 1500] + [65535] * 14, v._t)
        v.step(v._t + 0.02)
        assert [v.outputs[c] for c in (1, 2, 3)] == [want] * 3
    v.rc.apply([1900, 1500, 1500, 1500] + [65535] * 14, v._t)
    v.step(v._t + 0.02)
    s1, s2, s3 = (v.outputs[c] for c in (1, 2, 3))
    # roll: factors cos(pos + 90) at -60, +60, 180 deg: +0.87, -0.87, 0 about the collective
    assert s2 < s3 < s1 and abs((s1 - s3) - (s3 - s2)) <= 1


def test_arming_checks_of_the_heli():
    """ArduCopter/AP_Arming_Copter.cpp: ``run_pre_arm_checks`` always refuses with the
    interlock on ("Motor Interlock Enabled", even with ARMING_CHECK 0);
    ``rc_throttle_failsafe_checks`` "RC not found" before any input and "Collective below
    failsafe" under FS_THR_VALUE; ``arm_checks`` "Collective too high" above mid-stick plus
    THR_DZ; ``parameter_checks`` "Check FS_THR_VALUE" (RC3_MIN within 10 us of it) and
    "Motor Interlock not configured"; libraries/AP_Motors/AP_MotorsHeli.cpp
    ``arming_checks`` "Motors: H_RUNUP_TIME too small" and the unset collective angles."""
    def why(channels: dict[int, int] | None, **params: float) -> str | None:
        air = _Air(**params)
        if channels is not None:
            air.run(0.2, channels)
        failure = air.v.prearm_failure(air.t)
        return None if failure is None else failure[0]

    assert why(PAD) is None
    assert why(None) == "RC not found"
    assert why({**PAD, 8: 1900}) == "Motor Interlock Enabled"
    assert why({**PAD, 8: 1900}, ARMING_CHECK=0) == "Motor Interlock Enabled"
    assert why({**PAD, 3: 950}) == "Collective below failsafe"
    assert why({**PAD, 3: 1700}) == "Collective too high"
    assert why({**PAD, 3: 1700}, ARMING_CHECK=0) is None
    assert why(PAD, RC3_MIN=980) == "Check FS_THR_VALUE"
    assert why(PAD, RC8_OPTION=0) == "Motor Interlock not configured"
    assert why(PAD, H_RSC_RUNUP_TIME=1) == "Motors: H_RUNUP_TIME too small"
    assert why(PAD, H_COL_ANG_MIN=-10) == \
        "Motors: Set H_COL_ANG_MIN to measured min blade pitch in deg"


def test_set_up_heli_arms_and_flies_its_companions_pulses():
    """The set-up heli (HeliKind.model_defaults, the .parm file's values) takes the companion's
    arming sequence: pad pulses, arm over MAVLink, throttle up; the ESC's pulse reaches the
    model unchanged and the rotor spools up (sitl.heli's governor)."""
    rig = Rig("heli", dt=0.005)
    prm = rig.vehicle.params
    assert [prm[f"SERVO{c}_FUNCTION"] for c in (1, 2, 3, 4, 8)] == [51, 52, 53, 54, 58]
    rig.run(0.2, every=lambda t: rig.gcs.override(1, PAD), period=0.02)
    rig.arm()
    rig.run(3.0, every=lambda t: rig.gcs.override(1, {**PAD, 8: 1900}), period=0.02)
    assert rig.vehicle.outputs[8] == 1900 and rig.model.truth.rotor_rpm > 300
