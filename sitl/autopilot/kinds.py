"""What the emulated autopilot does differently by vehicle kind: one class per kind, a registry.

:data:`KINDS` maps ``"rover"``, ``"heli"`` and ``"copter"`` to a :class:`VehicleKind`, which
holds no state of its own (the vehicle keeps it: its RC overrides, its GUIDED and copter mode
controllers) and answers for one kind: its MAV_TYPE, parameters and boot mode, the servo outputs
of a step, the pre-arm checks beyond the common ones, the HEARTBEAT mode flags, a position
target, what a parameter change or an arm/mode change touches, and its own events. Outputs
(channels 1-based, pulses in microseconds):

* rover (:mod:`sitl.autopilot.rover_io`, ArduPilot Rover's own chain): steering on RCMAP_ROLL
  (1), throttle on RCMAP_THROTTLE (3). MANUAL takes the overrides through RCn_MIN/TRIM/MAX and
  the RCn_DZ dead zone (30 us) to a steering angle and a throttle percent, zero while the radio
  failsafe condition holds (0.5 s without a new override); HOLD is throttle 0, steering centred
  (ModeHold::update); GUIDED runs :class:`GuidedController`, which brakes to a stop without a
  target or 3 s after the last one. Every mode's throttle goes through MOT_SLEWRATE and
  MOT_THR_MIN to SERVOn pulses; disarmed the throttle output is its trim. FS_TIMEOUT after the
  radio failsafe condition began, FS_ACTION (HOLD) runs once.
* heli (:mod:`sitl.autopilot.heli_io`, ArduCopter TradHeli): each output channel's
  ``SERVOn_FUNCTION`` decides: RCIN passthrough (51..66, the set-up heli's 51-54 and 58) writes
  the input's last ``radio_in`` armed or not, held when the overrides stop (no receiver); the
  scaled passthrough (140..155) goes to its trim in a radio failsafe when ``SERVO_RC_FS_MSK``
  says so; the defaults (swash Motor1-3, tail Motor4, HeliRSC on 8) mix the sticks and run the
  rotor speed controller behind the motor interlock (channel 8). Copter's radio failsafe
  (1 s without new override input, or the collective below ``FS_THR_VALUE``) disarms on the
  ground and enters FS_THR_ENABLE's mode in the air; arming checks: "Motor Interlock Enabled",
  the collective checks on RCMAP_THROTTLE (3), the heli's "Motors:" parameter checks.
* copter (the notional position-controlled UAV, ``sitl.copter``; MAV_TYPE_QUADROTOR, ArduCopter
  modes, :mod:`sitl.autopilot.copter`): the modes give the model velocity / altitude / heading
  setpoints (``set_velocity_target``) and switch its motors with the armed state; the four motor
  outputs (SERVO_OUTPUT_RAW 1-4) report 1000 disarmed, 1100 armed on the ground and the thrust
  in flight.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import heli_io, modes
from sitl.autopilot.copter import (
    COPTER_BRAKE,
    COPTER_GUIDED,
    COPTER_LAND,
    COPTER_STABILIZE,
    CopterGains,
    Hold,
    Setpoint,
    copter_target_from_local_ned,
)
from sitl.autopilot.guided import GuidedGains, target_from_local_ned
from sitl.autopilot.nav import GRAVITY
from sitl.autopilot.params import COPTER_PARAMS, HELI_PARAMS, ROVER_PARAMS, ParamSpec
from sitl.autopilot.rover_io import (
    FS_NOTHING,
    FS_TERMINATE,
    STEER_HIGH,
    THROTTLE_HIGH,
    RoverIO,
    calibration_failure,
    control_in,
)

if TYPE_CHECKING:
    from sitl.autopilot.vehicle import SimVehicle

__all__ = ["ARMING_CHECK_ALL", "ARMING_CHECK_RC", "KINDS", "VehicleKind", "kind_of"]

#: AP_Arming's ARMING_CHECK bits this emulation knows: all checks, and the RC checks (the
#: throttle-too-high refusals); the position a copter mode needs is checked whatever the value,
#: as ArduPilot's mandatory checks
ARMING_CHECK_ALL = 1 << 0
ARMING_CHECK_PARAMETERS = 1 << 4
ARMING_CHECK_RC = 1 << 6


def check_enabled(v: SimVehicle, check: int) -> bool:
    """Whether ARMING_CHECK asks for ``check`` (ArduPilot's ``AP_Arming::check_enabled``:
    bit 0 means all of them, 0 none)."""
    checks = int(v.params["ARMING_CHECK"])
    return checks == ARMING_CHECK_ALL or bool(checks & check)


class VehicleKind:
    """The behaviour of one kind of vehicle; the base class is what the kinds share."""

    name = ""
    mav_type = 0
    params: tuple[ParamSpec, ...] = ()
    #: the mode at boot (ArduPilot number)
    boot_mode = modes.HELI_STABILIZE
    #: what the RC override timeout's STATUSTEXT says happens
    override_timeout_action = "throttle to failsafe"
    #: whether an unforced disarm is refused in the air
    refuses_disarm_airborne = True

    def model_defaults(self, model: Any) -> dict[str, float]:
        """Autopilot parameters tuned to the model (as a set-up vehicle would be)."""
        return {}

    def guided_gains(self, v: SimVehicle) -> GuidedGains:
        """The rover GUIDED controller's gains (defaults: unused by this kind)."""
        return GuidedGains()

    def copter_gains(self, v: SimVehicle) -> CopterGains:
        """The copter modes' gains (defaults: unused by this kind)."""
        return CopterGains()

    def boot(self, v: SimVehicle) -> None:
        """Set the RC failsafe values and the outputs at boot (beyond 1500 everywhere)."""

    def radio_events(self, v: SimVehicle, now: float) -> bool:
        """This kind's own RC-input events before the outputs of a step; False: the common
        override timeout applies instead (its STATUSTEXT says ``override_timeout_action``)."""
        return False

    def outputs(self, v: SimVehicle, now: float, dt: float, timeout: float) -> dict[int, int]:
        """The servo outputs this step changes, by channel."""
        raise NotImplementedError

    def prearm_failure(self, v: SimVehicle, now: float) -> tuple[str, str] | None:
        """Why an unforced arm is refused (STATUSTEXT after "PreArm: ", reason), or None."""
        return None

    def mode_flags(self, v: SimVehicle) -> int:
        """HEARTBEAT base_mode flags of the current mode."""
        return mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED

    def position_target(self, v: SimVehicle, msg: Any, now: float, src_sys: int) -> None:
        """SET_POSITION_TARGET_LOCAL_NED addressed to this vehicle."""
        v.stats["guided_refused"] += 1

    def param_changed(self, v: SimVehicle, name: str) -> None:
        """React to parameter ``name`` having changed."""

    def mode_entered(self, v: SimVehicle, mode: int) -> None:
        """The mode has just changed to ``mode``."""

    def armed_changed(self, v: SimVehicle) -> None:
        """The vehicle has just armed or disarmed."""

    def takeoff(self, v: SimVehicle, altitude: float, now: float) -> bool | None:
        """MAV_CMD_NAV_TAKEOFF; None: not supported by this kind."""
        return None

    def events(self, v: SimVehicle, now: float) -> None:
        """This kind's events after the physics of a step."""


class RoverKind(VehicleKind):
    """ArduPilot Rover: MANUAL, HOLD and GUIDED on an Ackermann truck, with its RC input, radio
    failsafe and motor output (:mod:`sitl.autopilot.rover_io`)."""

    name = "rover"
    mav_type = mavlink.MAV_TYPE_GROUND_ROVER
    params = ROVER_PARAMS
    boot_mode = modes.ROVER_MANUAL
    override_timeout_action = ""
    refuses_disarm_airborne = False

    def model_defaults(self, model: Any) -> dict[str, float]:
        """The set-up truck, as configs/ardupilot/rover-emaxx.parm sets it: channels from the
        model, its servo and ESC calibrated to 1000..2000 us on input and output (the
        companion's RC_CHANNELS_OVERRIDE range), MOT_SLEWRATE 1000, MOT_THR_MIN over the ESC's
        neutral band, the GUIDED controller's geometry and cruise point from the model."""
        p = getattr(model, "params", None)
        out: dict[str, float] = {}
        if p is None:
            return out
        if hasattr(p, "steering_channel"):
            out["RCMAP_ROLL"] = p.steering_channel
        if hasattr(p, "throttle_channel"):
            out["RCMAP_THROTTLE"] = p.throttle_channel
        for ch in {int(out.get("RCMAP_ROLL", 1)), int(out.get("RCMAP_THROTTLE", 3))}:
            out.update({f"RC{ch}_MIN": 1000, f"RC{ch}_MAX": 2000,
                        f"SERVO{ch}_MIN": 1000, f"SERVO{ch}_MAX": 2000})
        # The companion shapes the throttle itself and brakes by reverse pulses eased as the
        # truck slows: a slew limit lags the easing, and the ESC then backs the stopped truck
        # up (leader-silent fault run, from 3 m/s: 0.71 m/s at 100 %/s, 0.65 at 300, 0.32 at 500,
        # 0.16 at 1000, the most MOT_SLEWRATE allows; the .parm file's value).
        out["MOT_SLEWRATE"] = 1000
        if hasattr(p, "max_steer_deg"):
            out["STEER_MAX_DEG"] = p.max_steer_deg
        if hasattr(p, "wheelbase_m"):
            out["WHEELBASE_M"] = p.wheelbase_m
        if hasattr(p, "max_speed_fwd_mps"):
            # Cruise point: 2 m/s on the ESC's linear map beyond its deadband.
            out["CRUISE_SPEED"] = 2.0
            out["CRUISE_THROTTLE"] = min(100.0, 100.0 * 2.0 / p.max_speed_fwd_mps)
        if hasattr(p, "esc_deadband_us"):
            out["MOT_THR_MIN"] = min(20, math.ceil(100.0 * p.esc_deadband_us / 500.0))
        return out

    def guided_gains(self, v: SimVehicle) -> GuidedGains:
        prm = v.params
        return GuidedGains(
            cruise_speed=prm["CRUISE_SPEED"], cruise_throttle=prm["CRUISE_THROTTLE"] / 100.0,
            speed_p=prm["ATC_SPEED_P"], speed_i=prm["ATC_SPEED_I"], brake=prm["ATC_BRAKE"] > 0,
            steer_p=prm["ATC_STR_ANG_P"], steer_max=math.radians(prm["STEER_MAX_DEG"]),
            wheelbase=prm["WHEELBASE_M"])

    def boot(self, v: SimVehicle) -> None:
        v.rover = RoverIO()

    def radio_events(self, v: SimVehicle, now: float) -> bool:
        """``Rover::read_radio`` each step: on new override input each live channel's control
        input is read again (``RC_Channels::read_input``; a channel without a live override
        keeps its last one, there being no receiver), then the radio failsafe
        (:class:`~sitl.autopilot.rover_io.RadioFailsafe`) and its action."""
        io: RoverIO = v.rover
        cfg = io.settings(v.params)
        timeout = v.override_timeout()
        rc = v.rc
        new = rc.take_new_input() and rc.any_active(now, timeout)
        pwm = None
        if new:
            if rc.is_overridden(cfg.steer_ch, now, timeout):
                io.steer_in = control_in(rc.value(cfg.steer_ch, now, timeout), *cfg.steer_rc,
                                         STEER_HIGH)
            if rc.is_overridden(cfg.throttle_ch, now, timeout):
                pwm = rc.value(cfg.throttle_ch, now, timeout)
                io.throttle_in = control_in(pwm, *cfg.throttle_rc, THROTTLE_HIGH)
        what = io.failsafe.update(now, v.boot_time, new, pwm, v.params,
                                  v.mode == modes.ROVER_HOLD)
        if what == "trigger":
            v.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Radio Failsafe")
            rc.release_all()
            action = int(v.params["FS_ACTION"])
            if action == FS_TERMINATE:
                v.disarm(now, force=True)
            elif action != FS_NOTHING:
                v.set_mode(modes.ROVER_HOLD, now)
        elif what == "cleared":
            v.statustext(now, mavlink.MAV_SEVERITY_INFO, "Radio Failsafe Cleared")
        v.override_failsafe = io.failsafe.triggered
        return True

    def outputs(self, v: SimVehicle, now: float, dt: float, timeout: float) -> dict[int, int]:
        nav = v.nav
        steer_cd, thr_pct = 0.0, 0.0
        if v.mode == modes.ROVER_MANUAL:
            # Mode::get_pilot_input: no RC input (the failsafe condition) is zero.
            io = v.rover
            if not io.failsafe.active:
                steer_cd, thr_pct = io.steer_in, io.throttle_in
            v.guided.reset()
        elif v.mode == modes.ROVER_GUIDED and v.armed:
            v.guided.check_timeout(now) and v.statustext(
                now, mavlink.MAV_SEVERITY_WARNING, "target not received last 3secs, stopping")
            steer, thr = v.guided.update(now, nav.heading, nav.speed, nav.position, dt)
            steer_cd, thr_pct = STEER_HIGH * steer, THROTTLE_HIGH * thr
        io: RoverIO = v.rover
        return io.motors.output(io.settings(v.params), v.armed, steer_cd, thr_pct, dt)

    def prearm_failure(self, v: SimVehicle, now: float) -> tuple[str, str] | None:
        if check_enabled(v, ARMING_CHECK_RC):
            why = calibration_failure(v.params, {"Steer": v.steering_channel(),
                                                 "Throttle": v.throttle_channel()})
            if why is not None:
                return why, why
        return None

    def mode_flags(self, v: SimVehicle) -> int:
        if v.mode == modes.ROVER_MANUAL:
            return mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if v.mode == modes.ROVER_GUIDED:
            return mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        return mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED

    def position_target(self, v: SimVehicle, msg: Any, now: float, src_sys: int) -> None:
        if v.mode != modes.ROVER_GUIDED:
            v.stats["guided_refused"] += 1
            return
        if not v.trusted(src_sys):
            v.stats["denied"] += 1
            return
        target = target_from_local_ned(msg, v.nav.heading, v.nav.position,
                                       float(v.params["WP_SPEED"]))
        if isinstance(target, str):
            v.stats["guided_refused"] += 1
            return
        v.guided.set_target(target, now)
        v.stats["guided_targets"] += 1

    def param_changed(self, v: SimVehicle, name: str) -> None:
        v.guided.gains = self.guided_gains(v)

    def mode_entered(self, v: SimVehicle, mode: int) -> None:
        if mode == modes.ROVER_GUIDED:
            v.guided.enter()


class HeliKind(VehicleKind):
    """ArduCopter TradHeli (:mod:`sitl.autopilot.heli_io`): Copter's RC input and radio
    failsafe, the motor interlock and RSC, the heli's arming checks and the servo functions;
    the set-up heli passes the companion's servo pulses through (``SERVOn_FUNCTION`` 51..58)."""

    name = "heli"
    mav_type = mavlink.MAV_TYPE_HELICOPTER
    params = HELI_PARAMS

    def model_defaults(self, model: Any) -> dict[str, float]:
        """The set-up heli, as configs/ardupilot/heli-maxi-joker.parm sets it: the companion's
        swash (1-3), tail (4) and ESC (model's throttle channel) pulses reach the servos by RCIN
        passthrough; inputs and outputs over the companion's 1000..2000 us; channel 8 the motor
        interlock (RSC passthrough: on above 1 % of its range, as the companion's throttle
        leaves idle); the collective's blade pitch range from the model."""
        p = getattr(model, "params", None)
        if p is None:
            return {}
        channels = [*getattr(p, "swash_channels", (1, 2, 3)), getattr(p, "tail_channel", 4),
                    getattr(p, "throttle_channel", 8)]
        out: dict[str, float] = {}
        for ch in channels:
            out.update({f"SERVO{ch}_FUNCTION": heli_io.FN_RCIN1 + ch - 1,
                        f"RC{ch}_MIN": 1000, f"RC{ch}_MAX": 2000,
                        f"SERVO{ch}_MIN": 1000, f"SERVO{ch}_MAX": 2000})
        out["RC8_OPTION"] = heli_io.AUX_MOTOR_INTERLOCK
        if hasattr(p, "collective_min_deg"):
            out["H_COL_ANG_MIN"] = p.collective_min_deg
            out["H_COL_ANG_MAX"] = p.collective_max_deg
        return out

    def boot(self, v: SimVehicle) -> None:
        v.heli_io = heli_io.HeliIO()
        esc = getattr(getattr(v.model, "params", None), "throttle_channel", None)
        if esc is not None:
            v.outputs[int(esc)] = 1000  # the model's ESC starts off; no pulse until input
        v.outputs.update(heli_io.outputs(v, 0.0, v.boot_time))

    def radio_events(self, v: SimVehicle, now: float) -> bool:
        """``Copter::read_radio`` and, on a new failsafe, ``failsafe_radio_on_event``: disarm
        when ``should_disarm_on_failsafe`` (disarmed; STABILIZE/ACRO with the throttle-zero
        flag or landed; other modes landed), else FS_THR_ENABLE's mode
        (:func:`~sitl.autopilot.heli_io.failsafe_mode`); ``failsafe_radio_off_event`` says
        "Radio Failsafe Cleared" and leaves the mode."""
        what = heli_io.read_radio(v, now)
        io: heli_io.HeliIO = v.heli_io
        if what == "on":
            landed = bool(v.model.truth.on_ground)
            manual = v.mode in (heli_io.STABILIZE, heli_io.ACRO)
            if not v.armed or landed or (manual and io.throttle_zero(now)):
                v.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Radio Failsafe - Disarming")
                v.disarm(now, force=True)
            else:
                v.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Radio Failsafe")
                mode = heli_io.failsafe_mode(int(v.params["FS_THR_ENABLE"]))
                if mode is not None and mode != v.mode:
                    v.mode = mode
                    v.statustext(now, mavlink.MAV_SEVERITY_INFO, f"Mode {v.mode_name}")
        elif what == "off":
            v.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Radio Failsafe Cleared")
        v.override_failsafe = io.failsafe.radio
        return True

    def outputs(self, v: SimVehicle, now: float, dt: float, timeout: float) -> dict[int, int]:
        return heli_io.outputs(v, dt, now)

    def prearm_failure(self, v: SimVehicle, now: float) -> tuple[str, str] | None:
        why = heli_io.prearm_failure(v, check_enabled(v, ARMING_CHECK_RC),
                                     check_enabled(v, ARMING_CHECK_PARAMETERS))
        return None if why is None else (why, why)


class CopterKind(VehicleKind):
    """ArduCopter's STABILIZE, GUIDED, LAND and BRAKE on the notional UAV (``sitl.copter``)."""

    name = "copter"
    mav_type = mavlink.MAV_TYPE_QUADROTOR
    params = COPTER_PARAMS

    def copter_gains(self, v: SimVehicle) -> CopterGains:
        prm = v.params
        return CopterGains(
            wp_speed=prm["WPNAV_SPEED"] / 100.0, speed_up=prm["WPNAV_SPEED_UP"] / 100.0,
            speed_down=prm["WPNAV_SPEED_DN"] / 100.0,
            pilot_speed_up=prm["PILOT_SPEED_UP"] / 100.0,
            pilot_speed_down=prm["PILOT_SPEED_DN"] / 100.0,
            land_speed=prm["LAND_SPEED"] / 100.0, land_alt_low=prm["LAND_ALT_LOW"] / 100.0,
            pos_p=prm["PSC_POSXY_P"], timeout=prm["GUID_TIMEOUT"],
            disarm_delay=prm["DISARM_DELAY"])

    def boot(self, v: SimVehicle) -> None:
        v.rc.failsafe[v.throttle_channel()] = 1000
        v.outputs.update(dict.fromkeys(range(1, 5), 1000))

    def _stick(self, v: SimVehicle, channel: str, now: float, timeout: float) -> float:
        pw = v.rc.value(int(v.params[channel]), now, timeout)
        return min(max((pw - 1500.0) / 500.0, -1.0), 1.0)

    def outputs(self, v: SimVehicle, now: float, dt: float, timeout: float) -> dict[int, int]:
        nav = v.nav
        model = v.model
        on_ground = bool(model.truth.on_ground)
        model.set_motors(v.armed)
        if not v.armed:
            sp = Setpoint((0.0, 0.0, 0.0), None, None)
        elif v.mode == COPTER_GUIDED:
            sp, timed_out = v.copter.guided(now, nav.position, nav.velocity, on_ground)
            if timed_out:
                v.stats["guided_timeouts"] += 1
        elif v.mode == COPTER_LAND:
            home_z = float(v.home[2]) if v.home is not None else 0.0
            sp = v.copter.land(nav.position, nav.velocity, home_z)
        elif v.mode == COPTER_BRAKE:
            sp = v.copter.brake(nav.position, nav.velocity, on_ground)
        else:
            sp = v.copter.stabilize(
                self._stick(v, "RCMAP_ROLL", now, timeout),
                self._stick(v, "RCMAP_PITCH", now, timeout),
                self._stick(v, "RCMAP_THROTTLE", now, timeout),
                self._stick(v, "RCMAP_YAW", now, timeout), nav.heading, dt)
        model.set_velocity_target(sp.velocity, altitude=sp.altitude, heading=sp.heading)
        if not v.armed:
            pw = 1000
        elif on_ground and v.copter.hold is not Hold.TAKEOFF:
            pw = 1100
        else:
            up = float(model.truth.acceleration[2])
            pw = int(round(min(max(1500.0 + 400.0 * up / GRAVITY, 1100.0), 1900.0)))
        return dict.fromkeys(range(1, 5), pw)

    def prearm_failure(self, v: SimVehicle, now: float) -> tuple[str, str] | None:
        if v.mode in (COPTER_GUIDED, COPTER_BRAKE, COPTER_LAND) and not v.nav.valid:
            return "Need Position Estimate", "Need Position Estimate"
        if v.mode == COPTER_STABILIZE and check_enabled(v, ARMING_CHECK_RC):
            thr = v.rc.value(v.throttle_channel(), now, v.override_timeout())
            if thr > v.params["ARMING_THR_MAX"]:
                return "Throttle too high", "Throttle too high"
        return None

    def mode_flags(self, v: SimVehicle) -> int:
        flags = mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        if v.mode in (COPTER_GUIDED, COPTER_BRAKE):
            flags |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        return flags

    def position_target(self, v: SimVehicle, msg: Any, now: float, src_sys: int) -> None:
        if v.mode != COPTER_GUIDED or not v.armed:
            v.stats["guided_refused"] += 1
            return
        if not v.trusted(src_sys):
            v.stats["denied"] += 1
            return
        target = copter_target_from_local_ned(msg, v.nav.heading, v.nav.position)
        if isinstance(target, str):
            v.stats["guided_refused"] += 1
            return
        v.copter.set_target(target, now, v.nav.position)
        v.stats["guided_targets"] += 1

    def param_changed(self, v: SimVehicle, name: str) -> None:
        v.copter.gains = self.copter_gains(v)

    def _enter(self, v: SimVehicle, mode: int) -> None:
        airborne = v.armed and not bool(v.model.truth.on_ground)
        v.copter.enter(mode, airborne, v.nav.position)

    def mode_entered(self, v: SimVehicle, mode: int) -> None:
        self._enter(v, mode)

    def armed_changed(self, v: SimVehicle) -> None:
        self._enter(v, v.mode)

    def takeoff(self, v: SimVehicle, altitude: float, now: float) -> bool | None:
        """Accepted armed, in GUIDED, on the ground, for a positive altitude above home."""
        on_ground = bool(v.model.truth.on_ground)
        if not (v.armed and v.mode == COPTER_GUIDED and on_ground and altitude > 0):
            return False
        home_z = float(v.home[2]) if v.home is not None else float(v.nav.position[2])
        v.copter.takeoff(altitude, home_z, now)
        v.statustext(now, mavlink.MAV_SEVERITY_INFO, f"Takeoff to {altitude:.1f} m")
        return True

    def events(self, v: SimVehicle, now: float) -> None:
        """LAND's disarm on touchdown and the auto-disarm on the ground (module copter.py)."""
        if not v.armed:
            v.copter.ground_since = None
            return
        on_ground = bool(v.model.truth.on_ground)
        waited = v.copter.ground_timer(now, v.armed, on_ground)
        gains = v.copter.gains
        if v.mode == COPTER_LAND and waited >= gains.land_detect:
            v.armed = False
            v.statustext(now, mavlink.MAV_SEVERITY_INFO, "Land complete: Disarming motors")
            self._enter(v, v.mode)
        elif gains.disarm_delay > 0 and waited >= gains.disarm_delay:
            v.armed = False
            v.statustext(now, mavlink.MAV_SEVERITY_INFO, "Auto disarm: landed")
            self._enter(v, v.mode)


#: the kinds by name
KINDS: dict[str, VehicleKind] = {k.name: k for k in (RoverKind(), HeliKind(), CopterKind())}


def kind_of(model: Any) -> str:
    """"rover", "heli" or "copter", from the model's parameter dataclass (or class name)."""
    names = (type(getattr(model, "params", None)).__name__, type(model).__name__)
    for n in names:
        low = n.lower()
        for kind in KINDS:
            if kind in low:
                return kind
    raise ValueError(f"cannot tell whether {type(model).__name__} is a rover, a heli or a "
                     "copter; pass kind='rover', 'heli' or 'copter'")
