"""ArduPilot Rover's RC input, radio failsafe and motor output, for the emulated truck.

What the real firmware does between an RC_CHANNELS_OVERRIDE and the servo pulses, step by step
(each function names the ArduPilot source it follows; nothing is copied, the arithmetic is):

* **Input** (:func:`control_in`, ``RC_Channel::pwm_to_angle_dz_trim``): the channel's pulse,
  constrained to ``RCn_MIN..RCn_MAX``, is 0 within ``RCn_DZ`` of ``RCn_TRIM`` and otherwise
  scaled from the edge of the dead zone to the end of the range, in whole units (C integer
  division): steering -4500..4500 centidegrees (``channel_steer->set_angle(SERVO_MAX)``),
  throttle -100..100 percent (``set_angle(100)``), ``Rover::set_control_channels``. Rover sets a
  default dead zone of 30 us on its steering and throttle channels (``Rover::init_rc_in``).
* **New input** (``RC_Channels::read_input``): a frame of overrides counts as new RC input when
  at least one overridden channel is still live (``RC_Channel::update`` succeeds: within
  ``RC_OVERRIDE_TIME``), and only then are the control inputs read again; there is no RC
  receiver in this simulation, so a channel whose override lapsed keeps its last control input
  (``RC_Channel::update`` returns without touching it). With ``FS_THR_ENABLE`` 0 a companion
  that dies leaves its last throttle applied in MANUAL: only the radio failsafe zeroes it.
* **Radio failsafe** (:class:`RadioFailsafe`, ``Rover::radio_failsafe_check`` and
  ``Rover::failsafe_trigger``): with ``FS_THR_ENABLE`` the failsafe condition holds while the
  throttle pulse is below ``FS_THR_VALUE`` or no new input came for 0.5 s. While it holds, the
  pilot's steering and throttle are zero (``Mode::get_pilot_input``). Once it has held for
  ``FS_TIMEOUT`` the action runs once (not in HOLD): "Radio Failsafe", the overrides are cleared
  (``RC_Channels::clear_overrides``), then ``FS_ACTION``; when the condition ends, "Radio
  Failsafe Cleared" and the mode stays what it is.
* **Output** (:class:`Motors`, ``AP_MotorsUGV``): the throttle is slew limited to
  ``MOT_SLEWRATE`` percent per second (``get_slew_limited_throttle``, ``slew_limit_throttle``; 0
  disables it), a non-zero throttle is moved past ``MOT_THR_MIN`` (``get_scaled_throttle``), and
  both outputs become pulses about ``SERVOn_TRIM`` (``SRV_Channel::pwm_from_angle``, truncated
  toward trim). Disarmed, the throttle output is its trim (``output_regular``) while steering
  still moves.

``PILOT_STEER_TYPE`` is not emulated: at its default (0) ``Mode::get_pilot_input`` reverses the
steering while the throttle is negative and ``AP_MotorsUGV::output_regular`` reverses it back
(manual modes do not scale steering), so the steering servo follows the steering input in
either direction, which is what this module does.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

#: the steering input's range, centidegrees (Rover's SERVO_MAX)
STEER_HIGH = 4500
#: the throttle input's range, percent
THROTTLE_HIGH = 100
#: seconds without new RC input before the radio failsafe condition holds
#: (``Rover::radio_failsafe_check``)
RC_LOST_S = 0.5

#: FS_ACTION values (Rover's FailsafeAction)
FS_NOTHING, FS_RTL, FS_HOLD, FS_SMARTRTL, FS_SMARTRTL_HOLD, FS_TERMINATE = range(6)


def _trunc_div(a: int, b: int) -> int:
    """``a / b`` in C's integer division (toward zero)."""
    q = abs(a) // abs(b)
    return q if (a >= 0) == (b > 0) else -q


def control_in(pwm: int, minimum: int, trim: int, maximum: int, dead_zone: int,
               high: int) -> int:
    """An RC pulse as the channel's control input, -``high``..``high``
    (``RC_Channel::pwm_to_angle_dz_trim``, not reversed)."""
    r_in = min(max(int(pwm), minimum), maximum)
    trim_high = trim + dead_zone
    trim_low = trim - dead_zone
    if r_in > trim_high and maximum != trim_high:
        return _trunc_div(high * (r_in - trim_high), maximum - trim_high)
    if r_in < trim_low and trim_low != minimum:
        return _trunc_div(high * (r_in - trim_low), trim_low - minimum)
    return 0


def pwm_from_angle(scaled: float, minimum: int, trim: int, maximum: int, high: int) -> int:
    """A servo output -``high``..``high`` as its pulse (``SRV_Channel::pwm_from_angle``)."""
    scaled = min(max(float(scaled), -high), high)
    if scaled > 0:
        return trim + int(scaled * (maximum - trim) / high)
    return trim - int(-scaled * (trim - minimum) / high)


def rc_range(params: Any, channel: int) -> tuple[int, int, int, int]:
    """(``RCn_MIN``, ``RCn_TRIM``, ``RCn_MAX``, ``RCn_DZ``) of ``channel``."""
    p = f"RC{channel}_"
    return (int(params[p + "MIN"]), int(params[p + "TRIM"]), int(params[p + "MAX"]),
            int(params[p + "DZ"]))


def servo_range(params: Any, channel: int) -> tuple[int, int, int]:
    """(``SERVOn_MIN``, ``SERVOn_TRIM``, ``SERVOn_MAX``) of output ``channel``."""
    p = f"SERVO{channel}_"
    return int(params[p + "MIN"]), int(params[p + "TRIM"]), int(params[p + "MAX"])


def calibration_failure(params: Any, channels: dict[str, int]) -> str | None:
    """Why the RC calibration pre-arm check fails, or None: ``AP_Arming_Rover::
    rc_calibration_checks`` (steering and throttle: ``RCn_MIN`` above 1300 "radio min too
    high", ``RCn_MAX`` below 1700 "radio max too low") and ``AP_Arming::rc_calibration_checks``
    (a trim outside its channel's range)."""
    for name, ch in channels.items():
        mn, trim, mx, _ = rc_range(params, ch)
        if mn > 1300:
            return f"{name} radio min too high"
        if mx < 1700:
            return f"{name} radio max too low"
        if mn > trim:
            return f"RC{ch}_MIN is greater than RC{ch}_TRIM"
        if mx < trim:
            return f"RC{ch}_MAX is less than RC{ch}_TRIM"
    return None


@dataclass
class RadioFailsafe:
    """Rover's radio failsafe state (``Rover::failsafe``: its bits, triggered, start time)."""

    #: the condition holds (FAILSAFE_EVENT_THROTTLE in ``failsafe.bits``)
    active: bool = False
    #: the action ran for the current condition (``failsafe.triggered``)
    triggered: bool = False
    start_time: float = 0.0
    #: when new RC input last arrived (``failsafe.last_valid_rc_ms``); None: never, since boot
    last_valid: float | None = None
    #: the throttle channel's last input pulse (``RC_Channel::radio_in``: 0 until one came)
    throttle_pwm: int = 0
    #: how many times the action ran
    events: int = 0

    def update(self, now: float, boot: float, new_input: bool, throttle_pwm: int | None,
               params: Any, in_hold: bool) -> str | None:
        """One ``Rover::read_radio``; returns "trigger", "cleared" or None.

        ``new_input``: a new override frame with a live channel arrived since the last call;
        ``throttle_pwm``: the throttle channel's pulse when it was overridden."""
        if new_input:
            self.last_valid = now
            if throttle_pwm is not None:
                self.throttle_pwm = int(throttle_pwm)
        if not params["FS_THR_ENABLE"]:
            return None
        since = self.last_valid if self.last_valid is not None else boot
        failed = self.throttle_pwm < params["FS_THR_VALUE"] or now - since > RC_LOST_S
        return self._trigger(now, failed, params["FS_TIMEOUT"], in_hold)

    def _trigger(self, now: float, on: bool, timeout: float, in_hold: bool) -> str | None:
        """``Rover::failsafe_trigger`` for the throttle event alone."""
        was = self.active
        self.active = on
        if on and not was:
            self.start_time = now
        if not on:
            cleared = self.triggered
            self.triggered = False
            return "cleared" if cleared else None
        if not self.triggered and now - self.start_time > timeout and not in_hold:
            self.triggered = True
            self.events += 1
            return "trigger"
        return None


class Motors:
    """``AP_MotorsUGV`` for a regular steering + throttle frame: slew rate, MOT_THR_MIN and the
    servo pulses."""

    def __init__(self) -> None:
        #: the last slew-limited throttle, percent (``_throttle_prev``)
        self.throttle_prev = 0.0

    def slew(self, throttle: float, dt: float, rate: float) -> float:
        """Throttle (percent) after the slew limit of ``rate`` percent per second; remembers it."""
        if rate > 0:
            step = rate * dt
            throttle = min(max(throttle, self.throttle_prev - step), self.throttle_prev + step)
        self.throttle_prev = throttle
        return throttle

    @staticmethod
    def scaled(throttle: float, throttle_min: float) -> float:
        """A non-zero throttle moved past ``MOT_THR_MIN`` (``get_scaled_throttle``, no expo)."""
        if throttle == 0.0 or throttle_min <= 0:
            return throttle
        return math.copysign(throttle_min, throttle) + throttle * (100.0 - throttle_min) / 100.0

    def output(self, cfg: RoverSettings, armed: bool, steering_cd: float, throttle_pct: float,
               dt: float) -> dict[int, int]:
        """The steering and throttle pulses of one ``AP_MotorsUGV::output``."""
        throttle = min(max(throttle_pct, -100.0), 100.0) if armed else 0.0
        throttle = self.slew(throttle, dt, cfg.slew_rate)
        steer_pw = pwm_from_angle(steering_cd, *cfg.steer_servo, STEER_HIGH)
        if not armed:
            return {cfg.steer_ch: steer_pw, cfg.throttle_ch: cfg.throttle_servo[1]}
        thr = self.scaled(throttle, cfg.throttle_min)
        return {cfg.steer_ch: steer_pw,
                cfg.throttle_ch: pwm_from_angle(thr, *cfg.throttle_servo, THROTTLE_HIGH)}


@dataclass(frozen=True, slots=True)
class RoverSettings:
    """The parameters the RC input and motors read each step, taken from the table once."""

    steer_ch: int
    throttle_ch: int
    steer_rc: tuple[int, int, int, int]
    throttle_rc: tuple[int, int, int, int]
    steer_servo: tuple[int, int, int]
    throttle_servo: tuple[int, int, int]
    slew_rate: float
    throttle_min: float

    @classmethod
    def of(cls, params: Any) -> RoverSettings:
        st, th = int(params["RCMAP_ROLL"]), int(params["RCMAP_THROTTLE"])
        return cls(st, th, rc_range(params, st), rc_range(params, th), servo_range(params, st),
                   servo_range(params, th), float(params["MOT_SLEWRATE"]),
                   min(max(float(params["MOT_THR_MIN"]), 0.0), 20.0))


@dataclass
class RoverIO:
    """What the emulated Rover keeps between steps: its radio failsafe and motors."""

    failsafe: RadioFailsafe = field(default_factory=RadioFailsafe)
    motors: Motors = field(default_factory=Motors)
    #: the steering (centidegrees) and throttle (percent) control inputs last read
    steer_in: int = 0
    throttle_in: int = 0
    _settings: RoverSettings | None = None
    _changes: int = -1

    def settings(self, params: Any) -> RoverSettings:
        """:class:`RoverSettings` of ``params``, read again only after a parameter changed."""
        if self._settings is None or params.changes != self._changes:
            self._settings = RoverSettings.of(params)
            self._changes = params.changes
        return self._settings
