"""At start-up the UGV and UAV daemons read the ArduPilot parameters they rely on (Rover;
Copter TradHeli) and say which do not match what their config needs.

:func:`ugv_expectations` turns a UGV config into :class:`Expectation` s (docs/deployment.md,
"ArduPilot parameters"; configs/ardupilot/rover-emaxx.parm is the set that meets them):

* always ``SYSID_MYGCS`` = ``links.vehicle.gcs_sysid`` (else the autopilot drops the companion's
  RC overrides, ``GCS_MAVLINK::handle_rc_channels_override``);
* with ``drive.output: rc_override``: ``RCMAP_ROLL`` / ``RCMAP_THROTTLE`` are the drive's
  channels; each channel's ``RCn_MIN`` / ``RCn_TRIM`` / ``RCn_MAX`` are its configured pulse range
  (Rover reads the input relative to them, ``RC_Channel::pwm_to_angle_dz_trim``); ``RCn_DZ`` is
  small enough that the first pulse the companion sends for a non-zero command is past the dead
  zone (steering: ``steering_deadband_us``; throttle: ``esc_deadband_us``, a whole input percent
  past it, since Rover reads the throttle in whole percents); ``RC_OVERRIDE_TIME`` > 0 (0
  disables overrides, -1 never lets them lapse); ``FS_THR_ENABLE`` on and ``FS_ACTION`` 2 (HOLD:
  0.5 s after the companion's last override the truck's throttle is zero, ``FS_TIMEOUT`` later
  it holds, ``Rover::radio_failsafe_check``, ``Rover::failsafe_trigger``); ``MOT_SLEWRATE`` 0
  or 1000 %/s (``AP_MotorsUGV::slew_limit_throttle``: slower, the throttle lags the easing of the
  companion's brake pulse and the ESC backs the stopped truck up);
* with ``drive.output: guided``: ``WP_SPEED`` >= ``drive.max_speed_mps`` (the emulation caps a
  velocity target at it).

:func:`uav_expectations` does the same for the helicopter (its docstring;
configs/ardupilot/heli-maxi-joker.parm).

:class:`ParamCheck` asks for them with PARAM_REQUEST_READ once the autopilot's HEARTBEAT was
heard, again each second for those unanswered (three rounds), and then logs one event per
parameter that does not match (``autopilot_param_mismatch``: ``param``, ``value``, ``expected``,
``why``; a warning), one for those never answered (``autopilot_params_unread``), or that all
match (``autopilot_params_ok``). :class:`ParamTap` is the vehicle endpoint with the check on it:
it hands the check what the node polls and sends its requests; everything else is the wrapped
endpoint's (the shell reopens and re-pins it as before).
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from companion.daemons.logs import EventLog
from companion.link.dialect import hybridswarm as mavlink

#: seconds between request rounds, and how many rounds before a parameter counts as unread
RETRY_S = 1.0
ROUNDS = 3
#: equality tolerance of a parameter value (ArduPilot sends integers cast to float)
TOLERANCE = 1e-3
#: the slowest throttle slew (percent per second) the companion's brake-by-reverse works with
MIN_SLEWRATE = 1000.0


@dataclass(frozen=True)
class Expectation:
    """One parameter the companion relies on: ``ok(value)``, shown as ``expected``."""

    param: str
    expected: str
    why: str
    ok: Callable[[float], bool]


def _equal(param: str, want: float, why: str) -> Expectation:
    return Expectation(param, f"{want:g}", why, lambda v: abs(v - want) <= TOLERANCE)


def _at_most(param: str, limit: float, why: str) -> Expectation:
    return Expectation(param, f"<= {limit:g}", why, lambda v: v <= limit + TOLERANCE)


def _channel(prefix: str, ch: int, pwm: Any, first_us: float, what: str) -> list[Expectation]:
    """RCn_MIN/TRIM/MAX equal to the configured range; RCn_DZ narrower than ``first_us``, where
    the companion's non-zero pulses start (any pulse past the dead zone is read as a non-zero
    input; Rover reads the throttle in whole percents, so a command under one percent reads 0
    and the speed loop's integral raises it)."""
    dz_max = max(0, math.ceil(first_us) - 1)
    rng = f"the {what} pulses the companion sends (drive.{prefix}_pwm)"
    return [
        _equal(f"RC{ch}_MIN", pwm.min, f"{what} input read relative to {rng}"),
        _equal(f"RC{ch}_TRIM", pwm.neutral, f"{what} input read relative to {rng}"),
        _equal(f"RC{ch}_MAX", pwm.max, f"{what} input read relative to {rng}"),
        _at_most(f"RC{ch}_DZ", dz_max,
                 f"a non-zero {what} starts {first_us:g} us from neutral: past the dead zone"),
    ]


def ugv_expectations(cfg: Any) -> list[Expectation]:
    """What a UGV config needs of ArduPilot Rover's parameters (module docstring)."""
    gcs = int(cfg.links.vehicle.gcs_sysid)
    out = [_equal("SYSID_MYGCS", gcs, "RC overrides and targets are taken from this id only "
                                      "(links.vehicle.gcs_sysid)")]
    d = cfg.drive
    if d.output == "guided":
        out.append(Expectation("WP_SPEED", f">= {d.max_speed_mps:g}",
                               "velocity targets are capped at it (drive.max_speed_mps)",
                               lambda v: v >= d.max_speed_mps - TOLERANCE))
        return out
    st, th = int(d.steering_channel), int(d.throttle_channel)
    out += [
        _equal("RCMAP_ROLL", st, "steering is overridden on drive.steering_channel"),
        _equal("RCMAP_THROTTLE", th, "throttle is overridden on drive.throttle_channel"),
        *_channel("steering", st, d.steering_pwm, float(d.steering_deadband_us), "steering"),
        *_channel("throttle", th, d.throttle_pwm, float(d.esc_deadband_us), "throttle"),
        Expectation("RC_OVERRIDE_TIME", "> 0",
                    "0 disables RC overrides, -1 never lets a dead companion's lapse",
                    lambda v: v > 0),
        Expectation("FS_THR_ENABLE", "1 or 2",
                    "the radio failsafe zeroes the throttle 0.5 s after the last override",
                    lambda v: round(v) in (1, 2)),
        _equal("FS_ACTION", 2, "a failsafe holds the truck where it is (HOLD), not RTL"),
        Expectation("MOT_SLEWRATE", f"0 or >= {MIN_SLEWRATE:g}",
                    "a slower throttle slew lags the brake and backs the stopped truck up",
                    lambda v: v <= TOLERANCE or v >= MIN_SLEWRATE - TOLERANCE),
    ]
    return out


def _function_ok(want: int) -> Callable[[float], bool]:
    return lambda v: abs(v - want) <= TOLERANCE


def uav_expectations(cfg: Any) -> list[Expectation]:
    """What a UAV config (``control: fuzzy``) needs of ArduCopter TradHeli's parameters
    (configs/ardupilot/heli-maxi-joker.parm meets them; docs/deployment.md):

    * ``SYSID_MYGCS`` = ``links.vehicle.gcs_sysid``; ``RC_OVERRIDE_TIME`` > 0;
    * each of the companion's servo channels (swash 1-3, tail, throttle) passed through to the
      same output: ``SERVOn_FUNCTION`` = 50 + n (RCINn, ``SRV_Channel::output_ch``), so the eq 17
      pulses reach the servos unchanged;
    * the throttle on channel 8 is the motor interlock (``RC8_OPTION`` 32): without it arming is
      refused ("Motor Interlock not configured", ``AP_Arming_Copter::parameter_checks``);
      ``RC8_MIN`` >= the idle pulse, so the interlock is off at idle when the companion arms
      ("Motor Interlock Enabled" otherwise);
    * ``FS_THR_VALUE`` below the lowest pulse the companion sends on the collective channel
      (``RCMAP_THROTTLE``'s swash servo), else "Collective below failsafe" refuses arming and
      three such frames set the radio failsafe (``Copter::set_throttle_and_failsafe``), which
      disarms on the pad;
    * ``H_COL_ANG_MIN`` / ``H_COL_ANG_MAX`` set (their defaults -10 / 10 refuse arming,
      ``AP_MotorsHeli::arming_checks``).

    ``control: guided`` (a position-controlled copter) checks ``SYSID_MYGCS`` only.
    """
    gcs = int(cfg.links.vehicle.gcs_sysid)
    out = [_equal("SYSID_MYGCS", gcs, "RC overrides are taken from this id only "
                                      "(links.vehicle.gcs_sysid)")]
    if getattr(cfg, "control", "fuzzy") == "guided":
        return out
    sv = cfg.airframe.servos
    servos = {"swash1": sv.swash1, "swash2": sv.swash2, "swash3": sv.swash3, "tail": sv.tail,
              "throttle": sv.throttle}
    out.append(Expectation("RC_OVERRIDE_TIME", "> 0", "0 disables RC overrides",
                           lambda v: v > 0))
    for name, servo in servos.items():
        ch = int(servo.channel)
        out.append(Expectation(f"SERVO{ch}_FUNCTION", f"{50 + ch}",
                               f"RCIN{ch} passthrough: the {name} pulse reaches its servo "
                               "unchanged", _function_ok(50 + ch)))
    thr = sv.throttle
    if int(thr.channel) == 8:
        out += [
            _equal("RC8_OPTION", 32, "the throttle channel is the motor interlock"),
            Expectation("RC8_MIN", f">= {float(cfg.throttle.idle):g}",
                        "the interlock is off at the idle throttle the companion arms at",
                        lambda v: v >= float(cfg.throttle.idle) - TOLERANCE),
        ]
    low = min(float(s.min) for s in servos.values() if int(s.channel) == 3) \
        if any(int(s.channel) == 3 for s in servos.values()) else None
    if low is not None:
        out.append(Expectation("FS_THR_VALUE", f"< {low:g}",
                               "the collective channel's lowest pulse must not read as a "
                               "radio failsafe", lambda v: v < low))
    out += [
        Expectation("H_COL_ANG_MIN", "!= -10", "the default refuses arming",
                    lambda v: abs(v + 10) > TOLERANCE),
        Expectation("H_COL_ANG_MAX", "!= 10", "the default refuses arming",
                    lambda v: abs(v - 10) > TOLERANCE),
    ]
    return out


class ParamCheck:
    """Reads the expected parameters from the autopilot ``target`` and reports once."""

    def __init__(self, expectations: list[Expectation], target: int, log: EventLog) -> None:
        self.expectations = expectations
        self.target = int(target)
        self.log = log
        self.values: dict[str, float] = {}
        self.heard = False
        self.rounds = 0
        self.next_round: float | None = None
        self.done = False
        #: the events logged: (event, fields)
        self.reports: list[tuple[str, dict[str, Any]]] = []

    def observe(self, msg: Any) -> None:
        """Take a polled message: the autopilot's HEARTBEAT starts the check, its PARAM_VALUE
        answers it."""
        if msg.get_srcSystem() != self.target:
            return
        kind = msg.get_type()
        if kind == "HEARTBEAT" and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID:
            self.heard = True
        elif kind == "PARAM_VALUE":
            name = msg.param_id.split("\x00", 1)[0] if isinstance(msg.param_id, str) else \
                msg.param_id.decode("ascii", "replace").split("\x00", 1)[0]
            self.values[name] = float(msg.param_value)

    def missing(self) -> list[str]:
        return [e.param for e in self.expectations if e.param not in self.values]

    def step(self, now: float, send: Callable[[Any], None]) -> None:
        """Send a due round of requests, or report when answered or out of rounds."""
        if self.done or not self.heard:
            return
        missing = self.missing()
        if not missing or (self.rounds >= ROUNDS and now >= (self.next_round or now)):
            self._report()
            return
        if self.next_round is not None and now < self.next_round:
            return
        for name in missing:
            send(mavlink.MAVLink_param_request_read_message(self.target, 1, name.encode(), -1))
        self.rounds += 1
        self.next_round = now + RETRY_S

    def _report(self) -> None:
        self.done = True
        bad = 0
        for e in self.expectations:
            value = self.values.get(e.param)
            if value is None or e.ok(value):
                continue
            bad += 1
            self._event(logging.WARNING, "autopilot_param_mismatch", param=e.param,
                        value=value, expected=e.expected, why=e.why)
        missing = self.missing()
        if missing:
            self._event(logging.WARNING, "autopilot_params_unread", params=missing,
                        rounds=self.rounds)
        elif not bad:
            self._event(logging.INFO, "autopilot_params_ok", checked=len(self.expectations))

    def _event(self, level: int, event: str, **fields: Any) -> None:
        self.reports.append((event, fields))
        self.log.event(level, event, **fields)


class ParamTap:
    """The vehicle endpoint with a :class:`ParamCheck` on what is polled from it."""

    def __init__(self, endpoint: Any, check: ParamCheck, clock: Callable[[], float]) -> None:
        self._endpoint = endpoint
        self.check = check
        self._clock = clock

    def poll(self) -> list[Any]:
        messages = self._endpoint.poll()
        check = self.check
        if not check.done:
            for msg in messages:
                check.observe(msg)
            check.step(self._clock(), self._endpoint.send)
        return messages

    def __getattr__(self, name: str) -> Any:
        return getattr(self._endpoint, name)


def with_param_check(node: Any, cfg: Any, clock: Callable[[], float],
                     log: EventLog | None = None) -> Any:
    """``node`` with its vehicle endpoint tapped by the start-up check of ``cfg``'s
    expectations (:func:`uav_expectations` for a UAV config, else :func:`ugv_expectations`;
    logged to ``log``, default the daemon's ``companion.uav`` / ``companion.ugv``)."""
    uav = getattr(cfg, "kind", "") == "uav"
    wanted = uav_expectations(cfg) if uav else ugv_expectations(cfg)
    check = ParamCheck(wanted, int(cfg.vehicle.sysid),
                       log or EventLog("companion.uav" if uav else "companion.ugv"))
    node.links.vehicle = ParamTap(node.links.vehicle, check, clock)
    return node
