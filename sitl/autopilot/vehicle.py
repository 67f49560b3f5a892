"""SimVehicle: one simulated vehicle (physics model + sensors) with its emulated autopilot.

The autopilot speaks MAVLink 2 (pymavlink's ardupilotmega dialect) on a byte endpoint
(``send_bytes`` / ``recv_bytes``, see :mod:`sitl.autopilot.link`), so the lockstep world runs it
over in-memory pipes and ``sitl vehicle`` over UDP. Time is always passed in: the caller runs
:meth:`SimVehicle.step` with the current (simulated or wall) time; nothing here reads a clock,
and nothing is global, so any number of vehicles share a process.

One :meth:`SimVehicle.step(now) <SimVehicle.step>` does, in order:

1. read and handle every MAVLink message waiting on the endpoint (malformed input is counted in
   ``stats["malformed"]`` and dropped);
2. compute the servo outputs from the mode, the RC overrides and the controllers;
3. advance the physics from the previous step to ``now`` in substeps of at most ``physics_dt``;
4. sample the sensors and refresh the navigation estimate;
5. detect events (override timeout, GUIDED timeout, crash) and send STATUSTEXT for them;
6. send the telemetry messages whose interval has come (:mod:`sitl.autopilot.streams`).

What it reports (HEARTBEAT, SYS_STATUS, GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE,
GPS_RAW_INT, SCALED_IMU, SERVO_OUTPUT_RAW, RC_CHANNELS, SYSTEM_TIME; HOME_POSITION,
AUTOPILOT_VERSION, GPS_GLOBAL_ORIGIN on request) comes from the sensor readings when a sensor
suite is given (the truth itself only when it is not). Geodetic positions come from ENU around
the field ``origin``, exactly on WGS-84 (``companion.link.geo.GeoFrame``); LOCAL_POSITION_NED is
relative to that origin (the EKF origin).

SYS_STATUS's sensor bits follow ArduPilot's ``GCS::update_sensor_status_flags``: the simulated
sensors are present, enabled and healthy; MAV_SYS_STATUS_GEOFENCE is healthy whenever the fence
has not failed (there is no fence: not present, not enabled, never failed), so a ground station
sees no breach; MAV_SYS_STATUS_PREARM_CHECK is always present, enabled while ARMING_CHECK is not
0, and then healthy when armed or when an arm request would pass the pre-arm checks (MAVSDK's
"armable"). SYSTEM_TIME carries the GPS's UTC once it has had a 3-D fix (ArduPilot's RTC is set
from GPS; 0 before), ``gps_epoch_s`` being the Unix time of simulated time 0.
FILE_TRANSFER_PROTOCOL is answered by :mod:`sitl.autopilot.ftp` (no files; AUTOPILOT_VERSION
does not claim MAV_PROTOCOL_CAPABILITY_FTP), the mission protocol by :mod:`sitl.autopilot.mission`
(home only; uploads refused with MAV_MISSION_UNSUPPORTED).

Outputs by vehicle kind (channels 1-based, pulses in microseconds):

* rover: steering on RCMAP_ROLL (1), throttle on RCMAP_THROTTLE (3). MANUAL passes live
  overrides through; a channel without a live override is centred (steering) or handed to the
  stop controller (throttle: brake to a standstill, then neutral 1500). HOLD, GUIDED-without-a-
  target, and disarmed all stop the same way. GUIDED runs :class:`GuidedController`.
* heli: every live override passes through (swash 1-3, tail 4, ESC 8 by default); without one
  a swash/tail channel goes to 1500 and the throttle to H_FS_THR_PWM (1000: the rotor spools
  down). While disarmed the throttle is forced to H_IDLE_PWM (1000) whatever is commanded. A
  crash reported by the model disarms (as ArduCopter's crash check).
* copter (the notional position-controlled UAV, ``sitl.copter``; MAV_TYPE_QUADROTOR, ArduCopter
  modes, see :mod:`sitl.autopilot.copter`): the modes give the model velocity / altitude /
  heading setpoints (``set_velocity_target``) and switch its motors with the armed state; the
  four motor outputs (SERVO_OUTPUT_RAW 1-4) report 1000 disarmed, 1100 armed on the ground and
  the thrust in flight. A crash disarms, as for the heli.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from operator import attrgetter, itemgetter
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link import codec
from companion.link.geo import GeoFrame
from companion.link.mavlink import decode_frames
from sitl.autopilot import ftp, mission, modes
from sitl.autopilot.commands import handle_command, handle_set_mode
from sitl.autopilot.copter import (
    COPTER_BRAKE,
    COPTER_GUIDED,
    COPTER_LAND,
    COPTER_STABILIZE,
    CopterGains,
    CopterModes,
    Hold,
    Setpoint,
    copter_target_from_local_ned,
)
from sitl.autopilot.guided import (
    GuidedController,
    GuidedGains,
    heading_to_ned_yaw,
    target_from_local_ned,
)
from sitl.autopilot.link import ByteEndpoint
from sitl.autopilot.params import (
    COMMON_PARAMS,
    COPTER_PARAMS,
    HELI_PARAMS,
    ROVER_PARAMS,
    ParamStore,
    decode_param_id,
)
from sitl.autopilot.rc import NUM_CHANNELS, RcOverrides
from sitl.autopilot.streams import DEFAULT_RATES_HZ, StreamScheduler
from sitl.tlog import DEFAULT_EPOCH_S

GRAVITY = 9.80665
# Earth magnetic field for SCALED_IMU's magnetometer, NED gauss (mid-latitude Europe).
EARTH_FIELD_NED_GAUSS = np.array([0.21, 0.01, 0.43])
_EARTH_FIELD_ENU = (float(EARTH_FIELD_NED_GAUSS[1]), float(EARTH_FIELD_NED_GAUSS[0]),
                    float(-EARTH_FIELD_NED_GAUSS[2]))
#: AP_Arming's ARMING_CHECK bits this emulation knows: all checks, and the RC checks (the
#: throttle-too-high refusals); the position a copter mode needs is checked whatever the value,
#: as ArduPilot's mandatory checks
ARMING_CHECK_ALL = 1 << 0
ARMING_CHECK_RC = 1 << 6
FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | 255  # "4.5.0 official"

_SENSOR_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
                | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | mavlink.MAV_SYS_STATUS_AHRS | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
_PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK
_GEOFENCE = mavlink.MAV_SYS_STATUS_GEOFENCE

#: wire layouts of the ardupilotmega messages this autopilot sends, by id (companion.link.codec)
_LAYOUT = {msgid: codec.layout(mavlink, msgid) for msgid in (
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_SYS_STATUS,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
    mavlink.MAVLINK_MSG_ID_SCALED_IMU, mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
    mavlink.MAVLINK_MSG_ID_RC_CHANNELS, mavlink.MAVLINK_MSG_ID_HOME_POSITION,
    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    mavlink.MAVLINK_MSG_ID_STATUSTEXT, mavlink.MAVLINK_MSG_ID_COMMAND_ACK,
    mavlink.MAVLINK_MSG_ID_TIMESYNC, mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME)}

_RC_OVERRIDE = codec.layout(mavlink, mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE)
_RC_OVERRIDE_ID0 = mavlink.MAVLINK_MSG_ID_RC_CHANNELS_OVERRIDE  # < 256: one id byte, then 0, 0
_RC_CHANNELS = attrgetter(*(f"chan{i}_raw" for i in range(1, NUM_CHANNELS + 1)))
_MAGIC_V2 = mavlink.PROTOCOL_MARKER_V2
_SERVO_CHANNELS = itemgetter(*range(1, 17))

#: AUTOPILOT_VERSION.capabilities: not MAV_PROTOCOL_CAPABILITY_FTP (no file server, :mod:`.ftp`)
_CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                 | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)


def _kind_of(model: Any) -> str:
    """"rover", "heli" or "copter", from the model's parameter dataclass (or class name)."""
    names = (type(getattr(model, "params", None)).__name__, type(model).__name__)
    for n in names:
        low = n.lower()
        for kind in ("rover", "heli", "copter"):
            if kind in low:
                return kind
    raise ValueError(f"cannot tell whether {type(model).__name__} is a rover, a heli or a "
                     "copter; pass kind='rover', 'heli' or 'copter'")


def _clip_i16(x: float) -> int:
    """Round to the nearest integer and saturate to int16 (MAVLink's scaled int16 fields)."""
    r = round(x)
    return -32768 if r < -32768 else (32767 if r > 32767 else r)


def _u16(x: float) -> int:
    """Round and saturate to uint16 (GPS_RAW_INT eph / epv; 65535 is "unknown")."""
    r = round(x)
    return 0 if r < 0 else (65535 if r > 65535 else r)


def _u32(x: float) -> int:
    """Round and saturate to uint32 (GPS_RAW_INT h_acc / v_acc / vel_acc)."""
    r = round(x)
    return 0 if r < 0 else (4294967295 if r > 4294967295 else r)


def _clip_i16_all(values: Iterable[float]) -> list[int]:
    """:func:`_clip_i16` of each value."""
    return [-32768 if r < -32768 else (32767 if r > 32767 else r) for r in map(round, values)]


Vec3 = tuple[float, float, float]
_ZERO3: Vec3 = (0.0, 0.0, 0.0)
_LEVEL_SPECIFIC_FORCE: Vec3 = (0.0, 0.0, -GRAVITY)


@dataclass(slots=True)
class NavEstimate:
    """What the autopilot believes (from the sensors), in the project's frames.

    position/velocity ENU around the field origin; heading CCW from east; angular_rate and
    specific_force body FRD (rad/s, m/s^2); gps_* the last GNSS fix as it would be reported,
    with the receiver's 1-sigma accuracy estimates ``gps_h_acc`` (per horizontal axis),
    ``gps_v_acc`` (m) and ``gps_s_acc`` (m/s); 0 when telemetry is the truth.
    Vectors are tuples of three floats (immutable: a reader may keep one without copying).
    """

    position: Vec3 = _ZERO3
    velocity: Vec3 = _ZERO3
    roll: float = 0.0
    pitch: float = 0.0
    heading: float = 0.0
    angular_rate: Vec3 = _ZERO3
    specific_force: Vec3 = _LEVEL_SPECIFIC_FORCE
    speed: float = 0.0
    gps_position: Vec3 = _ZERO3
    gps_velocity: Vec3 = _ZERO3
    gps_fix: int = mavlink.GPS_FIX_TYPE_3D_FIX
    gps_satellites: int = 14
    gps_hdop: float = 0.8
    gps_vdop: float = 1.2
    gps_h_acc: float = 0.0
    gps_v_acc: float = 0.0
    gps_s_acc: float = 0.0
    gps_time: float = 0.0
    valid: bool = False


@dataclass(slots=True)
class _FilterState:
    """The navigation filter's memory between steps (see ``SimVehicle._ingest_sensors``)."""

    t: float | None = None
    init: bool = False
    gyro: Vec3 = _ZERO3
    accel: Vec3 = _LEVEL_SPECIFIC_FORCE
    acc_enu: Vec3 = _ZERO3
    gps_t: float | None = None
    gps_v: Vec3 = _ZERO3


def _sample(sensor: Any, now: float, truth: Any) -> Any:
    """A sensor's reading at ``now`` (None when not due, or when the truth cannot be read)."""
    try:
        return sensor.sample(now, truth)
    except (ValueError, TypeError, AttributeError, FloatingPointError):
        return None


def _dcm_body_to_ned(roll: float, pitch: float, yaw: float) -> tuple[tuple[float, ...], ...]:
    """Body-to-NED direction cosine matrix (ZYX Euler), as nested tuples (fast for 3x3)."""
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    return ((cp * cy, sr * sp * cy - cr * sy, cr * sp * cy + sr * sy),
            (cp * sy, sr * sp * sy + cr * cy, cr * sp * sy - sr * cy),
            (-sp, sr * cp, cr * cp))


def _enu_to_body_frd(e: float, n: float, u: float, roll: float, pitch: float,
                     heading: float) -> Vec3:
    """``enu_to_body_frd`` on plain floats: ``R^T (n, e, -u)`` with R the body-to-NED DCM."""
    d = -u
    m = _dcm_body_to_ned(roll, pitch, math.pi / 2.0 - heading)
    return (m[0][0] * n + m[1][0] * e + m[2][0] * d,
            m[0][1] * n + m[1][1] * e + m[2][1] * d,
            m[0][2] * n + m[1][2] * e + m[2][2] * d)


class SimVehicle:
    """A simulated vehicle and the MAVLink autopilot it speaks.

    Arguments:
        model: a ``sitl.rover.Rover`` / ``sitl.heli.Helicopter`` (the model protocol of
            docs/architecture.md: ``step(dt, pulses)``, ``truth``, ``params``).
        endpoint: byte endpoint to the companion / ground station.
        sysid: MAVLink system id (component id 1, MAV_COMP_ID_AUTOPILOT1).
        origin: (lat, lon, alt AMSL) of the field origin, where ENU (0, 0, 0) is.
        kind: "rover", "heli" or "copter" (default: from the model's params class).
        sensors: optional mapping name -> sensor with ``sample(now, truth) -> reading | None``
            (names "gps", "imu", "compass", "baro"); without it telemetry is the truth.
        params: autopilot parameter overrides by name (see :mod:`sitl.autopilot.params`).
        rates_hz: telemetry rate overrides by message id.
        physics_dt: largest physics substep, s.
        start_time: the ``now`` of boot (time_boot_ms counts from it).
        gps_epoch_s: Unix time of simulated time 0, the simulated GPS's clock (SYSTEM_TIME);
            default the lockstep world's epoch, 2024-01-01T00:00:00Z.
    """

    def __init__(self, model: Any, endpoint: ByteEndpoint, sysid: int = 1, *,
                 origin: tuple[float, float, float] = (0.0, 0.0, 0.0),
                 kind: str | None = None,
                 sensors: Mapping[str, Any] | None = None,
                 params: Mapping[str, float] | None = None,
                 rates_hz: Mapping[int, float] | None = None,
                 physics_dt: float = 0.005,
                 start_time: float = 0.0,
                 compid: int = mavlink.MAV_COMP_ID_AUTOPILOT1,
                 gps_epoch_s: float = DEFAULT_EPOCH_S) -> None:
        if not 1 <= int(sysid) <= 255:
            raise ValueError(f"sysid must be 1..255, got {sysid}")
        if physics_dt <= 0:
            raise ValueError(f"physics_dt must be > 0, got {physics_dt}")
        self.model = model
        self.endpoint = endpoint
        self.kind = kind or _kind_of(model)
        if self.kind not in ("rover", "heli", "copter"):
            raise ValueError(f"kind must be 'rover', 'heli' or 'copter', got {self.kind!r}")
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.origin = tuple(float(v) for v in origin)
        self.geo = GeoFrame(*self.origin)
        self.sensors = dict(sensors or {})
        #: the filter's inputs, in the order it reads them (None where a sensor is absent)
        self._sensor_slots = tuple(self.sensors.get(name) for name in ("imu", "gps", "compass",
                                                                        "baro"))
        self.physics_dt = float(physics_dt)
        self.boot_time = float(start_time)
        self.gps_epoch_s = float(gps_epoch_s)
        self._rtc_set = False
        self._t: float | None = None

        overrides: dict[str, float] = {"SYSID_THISMAV": self.sysid}
        overrides.update(self._model_defaults())
        overrides.update(params or {})
        specs = COMMON_PARAMS + {"rover": ROVER_PARAMS, "heli": HELI_PARAMS,
                                 "copter": COPTER_PARAMS}[self.kind]
        self.params = ParamStore(specs, overrides)

        rates = dict(DEFAULT_RATES_HZ)
        rates.update(rates_hz or {})
        self.streams = StreamScheduler(rates)

        self.mav = mavlink.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.mav.robust_parsing = True

        failsafe = {ch: 1500 for ch in range(1, NUM_CHANNELS + 1)}
        if self.kind == "heli":
            failsafe[self._throttle_channel()] = int(self.params["H_FS_THR_PWM"])
        if self.kind == "copter":
            failsafe[self._throttle_channel()] = 1000
        self.rc = RcOverrides(failsafe)
        self.guided = GuidedController(self._guided_gains())
        self.copter = CopterModes(self._copter_gains())

        self.armed = False
        self.mode = modes.ROVER_MANUAL if self.kind == "rover" else modes.HELI_STABILIZE
        self.outputs: dict[int, int] = {ch: 1500 for ch in range(1, 17)}
        if self.kind == "heli":
            self.outputs[self._throttle_channel()] = int(self.params["H_IDLE_PWM"])
        if self.kind == "copter":
            self.outputs.update(dict.fromkeys(range(1, 5), 1000))
        self.nav = NavEstimate()
        self._filter = _FilterState()
        self.home: Vec3 | None = None
        self.crashed = False
        self.override_failsafe = False
        self.consumed_mah = 0.0
        self.statustexts: list[tuple[float, int, str]] = []
        self.stats: dict[str, int] = {
            "rx_messages": 0, "tx_messages": 0, "malformed": 0, "ignored_target": 0,
            "denied": 0, "rc_rejected_sysid": 0, "rc_accepted": 0, "guided_targets": 0,
            "guided_refused": 0, "guided_timeouts": 0, "unhandled": 0,
        }
        self._mav_type = {"rover": mavlink.MAV_TYPE_GROUND_ROVER,
                          "heli": mavlink.MAV_TYPE_HELICOPTER,
                          "copter": mavlink.MAV_TYPE_QUADROTOR}[self.kind]
        self._builder_map = self._builders()

    # ---------------------------------------------------------------------------------------
    # configuration helpers

    def _model_defaults(self) -> dict[str, float]:
        """Autopilot parameters tuned to the model (as a set-up vehicle would be)."""
        p = getattr(self.model, "params", None)
        out: dict[str, float] = {}
        if self.kind == "rover" and p is not None:
            if hasattr(p, "steering_channel"):
                out["RCMAP_ROLL"] = p.steering_channel
            if hasattr(p, "throttle_channel"):
                out["RCMAP_THROTTLE"] = p.throttle_channel
            if hasattr(p, "max_steer_deg"):
                out["STEER_MAX_DEG"] = p.max_steer_deg
            if hasattr(p, "wheelbase_m"):
                out["WHEELBASE_M"] = p.wheelbase_m
            if hasattr(p, "max_speed_fwd_mps"):
                # Cruise point: 2 m/s on the ESC's linear map beyond its deadband.
                out["CRUISE_SPEED"] = 2.0
                out["CRUISE_THROTTLE"] = min(100.0, 100.0 * 2.0 / p.max_speed_fwd_mps)
            if hasattr(p, "esc_deadband_us"):
                out["MOT_THR_MIN"] = min(40.0, 100.0 * p.esc_deadband_us / 500.0)
        if self.kind == "heli" and p is not None and hasattr(p, "throttle_channel"):
            out["RCMAP_THROTTLE"] = p.throttle_channel
        return out

    def _guided_gains(self) -> GuidedGains:
        if self.kind != "rover":
            return GuidedGains()
        prm = self.params
        return GuidedGains(
            cruise_speed=prm["CRUISE_SPEED"], cruise_throttle=prm["CRUISE_THROTTLE"] / 100.0,
            speed_p=prm["ATC_SPEED_P"], speed_i=prm["ATC_SPEED_I"], brake=prm["ATC_BRAKE"] > 0,
            steer_p=prm["ATC_STR_ANG_P"], steer_max=math.radians(prm["STEER_MAX_DEG"]),
            wheelbase=prm["WHEELBASE_M"], timeout=prm["GUID_TIMEOUT"])

    def _copter_gains(self) -> CopterGains:
        if self.kind != "copter":
            return CopterGains()
        prm = self.params
        return CopterGains(
            wp_speed=prm["WPNAV_SPEED"] / 100.0, speed_up=prm["WPNAV_SPEED_UP"] / 100.0,
            speed_down=prm["WPNAV_SPEED_DN"] / 100.0,
            pilot_speed_up=prm["PILOT_SPEED_UP"] / 100.0,
            pilot_speed_down=prm["PILOT_SPEED_DN"] / 100.0,
            land_speed=prm["LAND_SPEED"] / 100.0, land_alt_low=prm["LAND_ALT_LOW"] / 100.0,
            pos_p=prm["PSC_POSXY_P"], timeout=prm["GUID_TIMEOUT"],
            disarm_delay=prm["DISARM_DELAY"])

    def _throttle_channel(self) -> int:
        return int(self.params["RCMAP_THROTTLE"])

    def _steering_channel(self) -> int:
        return int(self.params["RCMAP_ROLL"])

    def _override_timeout(self) -> float:
        return float(self.params["RC_OVERRIDE_TIME"])

    def _trusted(self, sysid: int) -> bool:
        return self.params["SYSID_ENFORCE"] == 0 or sysid == int(self.params["SYSID_MYGCS"])

    @property
    def mode_name(self) -> str:
        """Name of the current mode."""
        return modes.mode_name(self.kind, self.mode)

    @property
    def truth(self):
        """The model's true state (for the world's traces; never sent on the wire)."""
        return self.model.truth

    # ---------------------------------------------------------------------------------------
    # the step

    def step(self, now: float) -> None:
        """Advance the vehicle to ``now`` (seconds); see the module docstring for the order."""
        now = float(now)
        if self._t is None:
            self._t = now
            self._update_nav(now)
            self.home = self.nav.position
        self._receive(now)
        self._events_before(now)
        dt = now - self._t
        if dt > 0:
            pulses = self._compute_outputs(now, dt)
            physics_dt = self.physics_dt
            n = max(1, math.ceil(dt / physics_dt - 1e-9))
            h = dt / n
            if abs(h - physics_dt) <= 1e-9 * physics_dt:
                # The configured step itself, not one differing in the last bits (a difference
                # of simulated times): the models keep their per-step factors.
                h = physics_dt
            model_step = self.model.step
            for _ in range(n):
                model_step(h, pulses)
            self._t = now
            if self.armed:
                self.consumed_mah += self.params["BATT_CURR_A"] * dt / 3.6
        self._update_nav(now)
        self._events_after(now)
        for msgid in self.streams.due(now):
            self.send_now(msgid, now)

    # ---------------------------------------------------------------------------------------
    # receiving

    def _receive(self, now: float) -> None:
        try:
            chunks = self.endpoint.recv_bytes()
        except OSError:
            self.stats["malformed"] += 1
            return
        datagram = bool(getattr(self.endpoint, "datagram", True))
        for chunk in chunks:
            chunk = bytes(chunk)
            done = self._fast_frames(chunk, now)
            msgs: list[Any] = []
            if done < len(chunk):
                try:
                    msgs = self._parse(chunk[done:] if done else chunk)
                except Exception:  # noqa: BLE001 - malformed input is counted, never fatal
                    self.stats["malformed"] += 1
                    self._reset_parser()
                    continue
            if datagram and self._reset_parser():
                # A frame left incomplete at the end of a datagram is truncated: dropped, so
                # that it cannot swallow the start of the next datagram.
                self.stats["malformed"] += 1
            for msg in msgs:
                if msg.get_type() == "BAD_DATA":
                    self.stats["malformed"] += 1
                    continue
                self.stats["rx_messages"] += 1
                try:
                    self._handle(msg, now)
                except (ValueError, TypeError, AttributeError, OverflowError, KeyError):
                    self.stats["malformed"] += 1

    def _fast_frames(self, data: bytes, now: float) -> int:
        """Handle the whole, valid, unsigned RC_CHANNELS_OVERRIDE frames at the start of ``data``
        (what a companion sends every loop) straight from their payloads, without message
        objects; how many bytes they took. Anything else stops it, for ``_parse`` to decode.

        The parser's counters and state end as pymavlink's ``parse_char`` would leave them
        (``total_packets_received``, ``total_bytes_received``, the expected length), as
        ``decode_frames`` does. Only on an idle parser of an unsigned link: a signed link needs
        pymavlink's checks.
        """
        mav = self.mav
        if mav.callback is not None or mav.buf_index != len(mav.buf) \
                or mav.signing.secret_key is not None:
            return 0
        layout = _RC_OVERRIDE
        n = len(data)
        i = 0
        while i + 12 <= n and data[i] == _MAGIC_V2 and data[i + 2] == 0 \
                and data[i + 7] == _RC_OVERRIDE_ID0 and data[i + 8] == 0 and data[i + 9] == 0:
            end = i + 12 + data[i + 1]
            if end > n or layout.crc(data[i + 1:end - 2]) != data[end - 2] | (data[end - 1] << 8):
                break
            values = layout.unpack(data[i + 10:end - 2])
            src_sys = data[i + 5]
            mav.total_packets_received += 1
            i = end
            self.stats["rx_messages"] += 1
            try:
                self._rc_override(src_sys, values[0], values[1], values[2:], now)
            except (ValueError, TypeError, AttributeError, OverflowError, KeyError):
                self.stats["malformed"] += 1
        if i:
            mav.total_bytes_received += i
            mav.have_prefix_error = False
            mav.expected_length = mavlink.HEADER_LEN_V2 + 2
        return i

    def _parse(self, data: bytes) -> list[Any]:
        """``mav.parse_buffer(data)`` as a list; whole valid frames at the start of ``data`` are
        decoded by ``decode_frames`` (the same messages and parser state), the rest by pymavlink."""
        mav = self.mav
        msgs: list[Any] = []
        if mav.callback is None and mav.buf_index == len(mav.buf):
            done = decode_frames(mav, mavlink, data, msgs)
            if done:
                data = data[done:]
                if not data:
                    return msgs
        msgs.extend(mav.parse_buffer(data) or [])
        return msgs

    def _reset_parser(self) -> int:
        """Discard a partial frame; how many bytes were pending."""
        pending = self.mav.buf_len()
        self.mav.buf = bytearray()
        self.mav.buf_index = 0
        self.mav.expected_length = mavlink.HEADER_LEN_V1 + 2
        self.mav.have_prefix_error = False
        return pending

    def _for_me(self, msg: Any) -> bool:
        return self._targets_me(getattr(msg, "target_system", 0),
                                getattr(msg, "target_component", 0))

    def _targets_me(self, target_system: int, target_component: int) -> bool:
        """Addressed to this vehicle (0 = broadcast); counts ``ignored_target`` when not."""
        ok = target_system in (0, self.sysid) and target_component in (0, self.compid)
        if not ok:
            self.stats["ignored_target"] += 1
        return ok

    def _rc_override(self, src_sys: int, target_system: int, target_component: int,
                     chans: tuple[int, ...], now: float) -> None:
        """RC_CHANNELS_OVERRIDE: the 18 ``chanN_raw``, taken from SYSID_MYGCS only."""
        if not self._targets_me(target_system, target_component):
            return
        if src_sys != int(self.params["SYSID_MYGCS"]):
            self.stats["rc_rejected_sysid"] += 1
            self.rc.rejected_sysid += 1
            return
        self.rc.apply(chans, now)
        self.stats["rc_accepted"] += 1

    def _handle(self, msg: Any, now: float) -> None:
        mtype = msg.get_type()
        src_sys = msg.get_srcSystem()
        src_comp = msg.get_srcComponent()
        if mtype == "HEARTBEAT":
            return
        if mtype == "COMMAND_LONG" or mtype == "COMMAND_INT":
            if not self._for_me(msg):
                return
            if mtype == "COMMAND_LONG":
                params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5,
                          msg.param6, msg.param7)
            else:
                params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.x, msg.y, msg.z)
            result = handle_command(self, int(msg.command), params, now, self._trusted(src_sys))
            if result == mavlink.MAV_RESULT_DENIED:
                self.stats["denied"] += 1
            self._send_fields(_LAYOUT[mavlink.MAVLINK_MSG_ID_COMMAND_ACK],
                int(msg.command), result, 0, 0, src_sys, src_comp)
            return
        if mtype == "SET_MODE":
            if getattr(msg, "target_system", 0) not in (0, self.sysid):
                self.stats["ignored_target"] += 1
                return
            result = handle_set_mode(self, msg.base_mode, msg.custom_mode, now,
                                     self._trusted(src_sys))
            self._send_fields(_LAYOUT[mavlink.MAVLINK_MSG_ID_COMMAND_ACK],
                mavlink.MAVLINK_MSG_ID_SET_MODE, result, 0, 0, src_sys, src_comp)
            return
        if mtype == "RC_CHANNELS_OVERRIDE":
            self._rc_override(src_sys, msg.target_system, msg.target_component,
                              _RC_CHANNELS(msg), now)
            return
        if mtype == "SET_POSITION_TARGET_LOCAL_NED":
            self._handle_position_target(msg, now, src_sys)
            return
        if mtype == "PARAM_REQUEST_LIST":
            if self._for_me(msg):
                for name in self.params.names():
                    self._send(self.params.param_value_message(name))
            return
        if mtype == "PARAM_REQUEST_READ":
            if not self._for_me(msg):
                return
            name = self.params.name_at(msg.param_index) if msg.param_index >= 0 else \
                decode_param_id(msg.param_id)
            if name is not None and name in self.params:
                self._send(self.params.param_value_message(name))
            return
        if mtype == "PARAM_SET":
            if not self._for_me(msg):
                return
            name = decode_param_id(msg.param_id)
            if name not in self.params:
                return
            if self._trusted(src_sys):
                if self.params.set(name, msg.param_value):
                    self._param_changed(name)
            else:
                self.stats["denied"] += 1
            self._send(self.params.param_value_message(name))
            return
        if mtype == "REQUEST_DATA_STREAM":
            if self._for_me(msg):
                self.streams.request_data_stream(int(msg.req_stream_id),
                                                 int(msg.req_message_rate),
                                                 bool(msg.start_stop))
            return
        if mtype == "TIMESYNC":
            if msg.tc1 == 0:
                self._send_fields(_LAYOUT[mavlink.MAVLINK_MSG_ID_TIMESYNC],
                    int((now - self.boot_time) * 1e9), msg.ts1, src_sys, src_comp)
            return
        service = _SERVICES.get(mtype)
        if service is not None:
            if self._for_me(msg):
                service(self, msg)
            return
        self.stats["unhandled"] += 1

    def _handle_ftp(self, msg: Any) -> None:
        """FILE_TRANSFER_PROTOCOL: the reply :mod:`sitl.autopilot.ftp` defines, sent to the
        requester (network 0), as ArduPilot's ``GCS_FTP::send_reply``."""
        reply = ftp.reply_payload(msg.payload)
        if reply is not None:
            self._send(mavlink.MAVLink_file_transfer_protocol_message(
                0, msg.get_srcSystem(), msg.get_srcComponent(), list(reply)))

    def _handle_mission(self, msg: Any) -> None:
        """The mission protocol's messages: the answers :mod:`sitl.autopilot.mission` gives."""
        mtype = msg.get_type()
        to = (msg.get_srcSystem(), msg.get_srcComponent())
        kind = int(getattr(msg, "mission_type", mission.MISSION))
        if mtype == "MISSION_REQUEST_LIST":
            replies = mission.request_list(kind, to)
        elif mtype in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
            replies = mission.request_item(int(msg.seq), kind, self._geodetic(self._home()), to,
                                           mtype == "MISSION_REQUEST_INT")
        elif mtype == "MISSION_COUNT":
            replies = mission.upload(kind, to)
        else:
            replies = mission.clear_all(kind, to)
        for reply in replies:
            self._send(reply)

    def _handle_position_target(self, msg: Any, now: float, src_sys: int) -> None:
        if not self._for_me(msg):
            return
        if self.kind == "copter":
            self._copter_position_target(msg, now, src_sys)
            return
        if self.kind != "rover" or self.mode != modes.ROVER_GUIDED:
            self.stats["guided_refused"] += 1
            return
        if not self._trusted(src_sys):
            self.stats["denied"] += 1
            return
        target = target_from_local_ned(msg, self.nav.heading, self.nav.position,
                                       float(self.params["WP_SPEED"]))
        if isinstance(target, str):
            self.stats["guided_refused"] += 1
            return
        self.guided.set_target(target, now)
        self.stats["guided_targets"] += 1

    def _copter_position_target(self, msg: Any, now: float, src_sys: int) -> None:
        if self.mode != COPTER_GUIDED or not self.armed:
            self.stats["guided_refused"] += 1
            return
        if not self._trusted(src_sys):
            self.stats["denied"] += 1
            return
        target = copter_target_from_local_ned(msg, self.nav.heading, self.nav.position)
        if isinstance(target, str):
            self.stats["guided_refused"] += 1
            return
        self.copter.set_target(target, now, self.nav.position)
        self.stats["guided_targets"] += 1

    def _param_changed(self, name: str) -> None:
        if self.kind == "rover":
            self.guided.gains = self._guided_gains()
        if self.kind == "copter":
            self.copter.gains = self._copter_gains()
        if name in ("H_FS_THR_PWM", "RCMAP_THROTTLE") and self.kind == "heli":
            self.rc.failsafe[self._throttle_channel()] = int(self.params["H_FS_THR_PWM"])

    # ---------------------------------------------------------------------------------------
    # CommandTarget (sitl.autopilot.commands)

    def _check_enabled(self, check: int) -> bool:
        """Whether ARMING_CHECK asks for ``check`` (ArduPilot's ``AP_Arming::check_enabled``:
        bit 0 means all of them, 0 none)."""
        checks = int(self.params["ARMING_CHECK"])
        return checks == ARMING_CHECK_ALL or bool(checks & check)

    def _prearm_failure(self, now: float) -> tuple[str, str] | None:
        """Why an unforced arm would be refused now, as (STATUSTEXT after "PreArm: ", reason);
        None when it would pass: crashed, (heli, with ARMING_CHECK's RC checks) the throttle
        above H_ARM_THR_MAX, (copter) ``_copter_prearm``."""
        if self.crashed:
            return "vehicle crashed", "crashed"
        if self.kind == "heli" and self._check_enabled(ARMING_CHECK_RC):
            thr = self.rc.value(self._throttle_channel(), now, self._override_timeout())
            if thr > self.params["H_ARM_THR_MAX"]:
                return "Throttle too high", "throttle too high"
        if self.kind == "copter":
            refused = self._copter_prearm(now)
            if refused:
                return refused, refused
        return None

    def arm(self, now: float, force: bool = False) -> tuple[bool, str]:
        """Arm; refused (unless forced) when a pre-arm check fails (``_prearm_failure``)."""
        if self.armed:
            return True, "already armed"
        failure = None if force else self._prearm_failure(now)
        if failure is not None:
            self.statustext(now, mavlink.MAV_SEVERITY_CRITICAL, f"PreArm: {failure[0]}")
            return False, failure[1]
        self.armed = True
        self.guided.reset()
        if self.kind == "copter":
            self._copter_enter(self.mode)
        self.home = self.nav.position
        self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Arming motors")
        return True, ""

    def disarm(self, now: float, force: bool = False) -> tuple[bool, str]:
        """Disarm; a heli in the air refuses unless forced."""
        if not self.armed:
            return True, "already disarmed"
        if self.kind in ("heli", "copter") and not force \
                and not bool(self.model.truth.on_ground):
            self.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Disarm refused: in the air")
            return False, "flying"
        self.armed = False
        self.guided.reset()
        if self.kind == "copter":
            self._copter_enter(self.mode)
        self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Disarming motors")
        return True, ""

    def set_mode(self, custom_mode: int, now: float) -> bool:
        """Switch mode (ArduPilot numbers, :mod:`sitl.autopilot.modes`)."""
        if custom_mode not in modes.implemented(self.kind):
            self.statustext(now, mavlink.MAV_SEVERITY_WARNING,
                            f"Mode change to {modes.mode_name(self.kind, custom_mode)} failed")
            return False
        if custom_mode != self.mode:
            self.mode = custom_mode
            if self.kind == "rover" and custom_mode == modes.ROVER_GUIDED:
                self.guided.enter()
            if self.kind == "copter":
                self._copter_enter(custom_mode)
            self.guided.reset()
            self.statustext(now, mavlink.MAV_SEVERITY_INFO, f"Mode {self.mode_name}")
        return True

    def takeoff(self, altitude: float, now: float) -> bool | None:
        """MAV_CMD_NAV_TAKEOFF (copter): accepted armed, in GUIDED, on the ground, for a
        positive altitude above home; None (unsupported) for a rover or heli."""
        if self.kind != "copter":
            return None
        on_ground = bool(self.model.truth.on_ground)
        if not (self.armed and self.mode == COPTER_GUIDED and on_ground and altitude > 0):
            return False
        home_z = float(self.home[2]) if self.home is not None else float(self.nav.position[2])
        self.copter.takeoff(altitude, home_z, now)
        self.statustext(now, mavlink.MAV_SEVERITY_INFO, f"Takeoff to {altitude:.1f} m")
        return True

    def set_message_interval(self, msgid: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL."""
        return self.streams.set_interval(msgid, interval_us)

    def send_message_interval(self, msgid: int) -> None:
        """MESSAGE_INTERVAL for ``msgid``."""
        self._send_fields(_LAYOUT[mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL],
            msgid, self.streams.message_interval_us(msgid))

    # ---------------------------------------------------------------------------------------
    # outputs

    def _stop_throttle(self, dt: float) -> float:
        return self.guided.speed_control(0.0, self.nav.speed, dt)

    def _throttle_pulse(self, u: float) -> int:
        """Normalized throttle (+ forward) to an ESC pulse, stepping over the ESC deadband."""
        if abs(u) < 1e-4:
            return 1500
        db = 5.0 * self.params["MOT_THR_MIN"]
        return int(round(1500 + math.copysign(db + (500.0 - db) * min(abs(u), 1.0), u)))

    def _compute_outputs(self, now: float, dt: float) -> dict[int, int]:
        timeout = self._override_timeout()
        if self.kind == "rover":
            out = self._rover_outputs(now, dt, timeout)
        elif self.kind == "copter":
            out = self._copter_outputs(now, dt, timeout)
        else:
            out = self._heli_outputs(now, timeout)
        self.outputs.update(out)
        return dict(self.outputs)

    def _rover_outputs(self, now: float, dt: float, timeout: float) -> dict[int, int]:
        st_ch, th_ch = self._steering_channel(), self._throttle_channel()
        nav = self.nav
        if self.armed and self.mode == modes.ROVER_GUIDED:
            self.guided.check_timeout(now) and self.statustext(
                now, mavlink.MAV_SEVERITY_WARNING,
                f"target not received last {self.guided.gains.timeout:.1f} secs, stopping")
            steer, thr = self.guided.update(now, nav.heading, nav.speed, nav.position, dt)
            return {st_ch: int(round(1500 + 500 * steer)), th_ch: self._throttle_pulse(thr)}
        steer_pw = 1500
        if self.armed and self.mode == modes.ROVER_MANUAL:
            if self.rc.is_overridden(st_ch, now, timeout):
                steer_pw = self.rc.value(st_ch, now, timeout)
            if self.rc.is_overridden(th_ch, now, timeout):
                self.guided.reset()
                return {st_ch: steer_pw, th_ch: self.rc.value(th_ch, now, timeout)}
        return {st_ch: steer_pw, th_ch: self._throttle_pulse(self._stop_throttle(dt))}

    def _heli_outputs(self, now: float, timeout: float) -> dict[int, int]:
        out = self.rc.values(now, timeout, 16)
        if not self.armed:
            out[self._throttle_channel()] = int(self.params["H_IDLE_PWM"])
        return out

    def _copter_prearm(self, now: float) -> str:
        """The reason arming is refused ("" when it may arm)."""
        if self.mode in (COPTER_GUIDED, COPTER_BRAKE, COPTER_LAND) and not self.nav.valid:
            return "Need Position Estimate"
        if self.mode == COPTER_STABILIZE and self._check_enabled(ARMING_CHECK_RC):
            thr = self.rc.value(self._throttle_channel(), now, self._override_timeout())
            if thr > self.params["ARMING_THR_MAX"]:
                return "Throttle too high"
        return ""

    def _copter_enter(self, mode: int) -> None:
        airborne = self.armed and not bool(self.model.truth.on_ground)
        self.copter.enter(mode, airborne, self.nav.position)

    def _stick(self, channel: str, now: float, timeout: float) -> float:
        pw = self.rc.value(int(self.params[channel]), now, timeout)
        return min(max((pw - 1500.0) / 500.0, -1.0), 1.0)

    def _copter_outputs(self, now: float, dt: float, timeout: float) -> dict[int, int]:
        nav = self.nav
        model = self.model
        on_ground = bool(model.truth.on_ground)
        model.set_motors(self.armed)
        if not self.armed:
            sp = Setpoint((0.0, 0.0, 0.0), None, None)
        elif self.mode == COPTER_GUIDED:
            sp, timed_out = self.copter.guided(now, nav.position, nav.velocity, on_ground)
            if timed_out:
                self.stats["guided_timeouts"] += 1
        elif self.mode == COPTER_LAND:
            home_z = float(self.home[2]) if self.home is not None else 0.0
            sp = self.copter.land(nav.position, nav.velocity, home_z)
        elif self.mode == COPTER_BRAKE:
            sp = self.copter.brake(nav.position, nav.velocity, on_ground)
        else:
            sp = self.copter.stabilize(
                self._stick("RCMAP_ROLL", now, timeout), self._stick("RCMAP_PITCH", now, timeout),
                self._stick("RCMAP_THROTTLE", now, timeout),
                self._stick("RCMAP_YAW", now, timeout), nav.heading, dt)
        model.set_velocity_target(sp.velocity, altitude=sp.altitude, heading=sp.heading)
        if not self.armed:
            pw = 1000
        elif on_ground and self.copter.hold is not Hold.TAKEOFF:
            pw = 1100
        else:
            up = float(model.truth.acceleration[2])
            pw = int(round(min(max(1500.0 + 400.0 * up / GRAVITY, 1100.0), 1900.0)))
        return dict.fromkeys(range(1, 5), pw)

    def _copter_events(self, now: float) -> None:
        """LAND's disarm on touchdown and the auto-disarm on the ground (module copter.py)."""
        if not self.armed:
            self.copter.ground_since = None
            return
        on_ground = bool(self.model.truth.on_ground)
        waited = self.copter.ground_timer(now, self.armed, on_ground)
        gains = self.copter.gains
        if self.mode == COPTER_LAND and waited >= gains.land_detect:
            self.armed = False
            self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Land complete: Disarming motors")
            self._copter_enter(self.mode)
        elif gains.disarm_delay > 0 and waited >= gains.disarm_delay:
            self.armed = False
            self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Auto disarm: landed")
            self._copter_enter(self.mode)

    # ---------------------------------------------------------------------------------------
    # events

    def _events_before(self, now: float) -> None:
        if self.rc.check_timeout(now, self._override_timeout()):
            self.override_failsafe = True
            what = "stopping" if self.kind == "rover" else "throttle to failsafe"
            self.statustext(now, mavlink.MAV_SEVERITY_WARNING, f"RC override timeout: {what}")
        elif self.override_failsafe and self.rc.any_active(now, self._override_timeout()):
            self.override_failsafe = False
            self.statustext(now, mavlink.MAV_SEVERITY_INFO, "RC override resumed")

    def _events_after(self, now: float) -> None:
        crashed = bool(getattr(self.model.truth, "crashed", False))
        if crashed and not self.crashed:
            self.crashed = True
            self.statustext(now, mavlink.MAV_SEVERITY_EMERGENCY, "Crash: Disarming")
            if self.armed:
                self.armed = False
                self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Disarming motors")
        if self.kind == "copter":
            self._copter_events(now)

    # ---------------------------------------------------------------------------------------
    # navigation estimate

    def _update_nav(self, now: float) -> None:
        truth = self.model.truth
        nav = self.nav
        if not self.sensors:
            nav.position = tuple(truth.position.tolist())
            nav.velocity = tuple(truth.velocity.tolist())
            nav.roll, nav.pitch, nav.heading = float(truth.roll), float(truth.pitch), \
                float(truth.heading)
            nav.angular_rate = tuple(truth.angular_rate.tolist())
            ae, an, au = truth.acceleration.tolist()
            nav.specific_force = _enu_to_body_frd(ae, an, au + GRAVITY, nav.roll, nav.pitch,
                                                  nav.heading)
            nav.speed = float(getattr(truth, "speed", 0.0))
            nav.gps_position = nav.position
            nav.gps_velocity = nav.velocity
            nav.gps_time = now
            nav.valid = True
            return
        self._ingest_sensors(now, truth)

    def _ingest_sensors(self, now: float, truth: Any) -> None:
        """A small navigation filter on the sensor readings (what an EKF would report).

        Attitude: gyro integration (Euler rates) pulled toward the accelerometer tilt, corrected
        for the kinematic acceleration seen by GPS, with a 2 s time constant, and toward the
        compass heading with 0.5 s. Position/velocity: prediction with the accelerometer rotated
        to ENU, corrected at each GPS fix (gains 0.3 on position, 0.5 on velocity); height from
        the barometer (0.5 s). GPS bias and glitches pass through, as they would on an EKF; a
        reading without a 3-D fix is reported (GPS_RAW_INT) but not fused. Plain floats
        throughout (this runs every step of every vehicle).
        """
        nav = self.nav
        est = self._filter
        dt = 0.0 if est.t is None else max(0.0, now - est.t)
        est.t = now
        imu, gps, compass, baro = [
            None if sensor is None or now < sensor.not_before else _sample(sensor, now, truth)
            for sensor in self._sensor_slots]
        if gps is not None and gps.fix_type < mavlink.GPS_FIX_TYPE_3D_FIX:
            # No fix (sitl.sensors.GPS.inject_loss): report it, fuse nothing (dead reckoning).
            nav.gps_fix, nav.gps_satellites = int(gps.fix_type), int(gps.num_satellites)
            nav.gps_hdop, nav.gps_vdop, nav.gps_time = gps.hdop, gps.vdop, float(gps.time)
            nav.gps_h_acc, nav.gps_v_acc, nav.gps_s_acc = gps.h_acc, gps.v_acc, gps.s_acc
            gps = None
        if not est.init:
            if gps is None:
                return
            px, py, pz = gps.position
            nav.velocity = tuple(gps.velocity)
            nav.heading = float(compass.heading) if compass is not None else 0.0
            if baro is not None:
                pz = float(baro.altitude)
            nav.position = (px, py, pz)
            est.init = True
        if imu is not None:
            est.gyro = imu.gyro
            est.accel = imu.accel
        p, q, r = est.gyro
        roll, pitch, yaw = nav.roll, nav.pitch, heading_to_ned_yaw(nav.heading)
        px, py, pz = nav.position
        vx, vy, vz = nav.velocity
        if dt > 0:
            cr, sr, cp = math.cos(roll), math.sin(roll), max(math.cos(pitch), 1e-3)
            roll += (p + (q * sr + r * cr) * math.tan(pitch)) * dt
            pitch += (q * cr - r * sr) * dt
            yaw += (q * sr + r * cr) / cp * dt
            # Tilt reference: specific force minus the GPS-observed acceleration (body FRD).
            ae, an, au = est.acc_enu
            ax_b, ay_b, az_b = est.accel
            m = _dcm_body_to_ned(roll, pitch, math.pi / 2.0 - nav.heading)
            fx = ax_b - (m[0][0] * an + m[1][0] * ae - m[2][0] * au)
            fy = ay_b - (m[0][1] * an + m[1][1] * ae - m[2][1] * au)
            fz = az_b - (m[0][2] * an + m[1][2] * ae - m[2][2] * au)
            if fx * fx + fy * fy + fz * fz > 0.25 * GRAVITY * GRAVITY:
                k = min(1.0, dt / 2.0)
                roll += k * (math.atan2(-fy, -fz) - roll)
                pitch += k * (math.atan2(fx, math.hypot(fy, fz)) - pitch)
            # Kinematic acceleration from the accelerometer, for the velocity prediction.
            m = _dcm_body_to_ned(roll, pitch, yaw)
            acc_n = m[0][0] * ax_b + m[0][1] * ay_b + m[0][2] * az_b
            acc_e = m[1][0] * ax_b + m[1][1] * ay_b + m[1][2] * az_b
            acc_u = -(m[2][0] * ax_b + m[2][1] * ay_b + m[2][2] * az_b) - GRAVITY
            vx += acc_e * dt
            vy += acc_n * dt
            vz += acc_u * dt
            px += vx * dt
            py += vy * dt
            pz += vz * dt
        if compass is not None:
            err = math.atan2(math.sin(heading_to_ned_yaw(compass.heading) - yaw),
                             math.cos(heading_to_ned_yaw(compass.heading) - yaw))
            yaw += err * min(1.0, max(dt, 0.02) / 0.5)
        nav.roll, nav.pitch = roll, pitch
        nav.heading = heading_to_ned_yaw(yaw)
        if gps is not None:
            gx, gy, gz = gps.position
            gvx, gvy, gvz = gps.velocity
            gps_time = float(gps.time)
            if est.gps_t is not None and gps_time > est.gps_t:
                span = gps_time - est.gps_t
                ovx, ovy, ovz = est.gps_v
                ae, an, au = est.acc_enu
                est.acc_enu = (0.5 * ae + 0.5 * ((gvx - ovx) / span),
                               0.5 * an + 0.5 * ((gvy - ovy) / span),
                               0.5 * au + 0.5 * ((gvz - ovz) / span))
            est.gps_t, est.gps_v = gps_time, (gvx, gvy, gvz)
            px += 0.3 * (gx - px)
            py += 0.3 * (gy - py)
            vx += 0.5 * (gvx - vx)
            vy += 0.5 * (gvy - vy)
            vz += 0.5 * (gvz - vz)
            nav.gps_position, nav.gps_velocity = (gx, gy, gz), (gvx, gvy, gvz)
            nav.gps_fix = int(gps.fix_type)
            nav.gps_satellites = int(gps.num_satellites)
            nav.gps_hdop, nav.gps_vdop = gps.hdop, gps.vdop
            nav.gps_h_acc, nav.gps_v_acc, nav.gps_s_acc = gps.h_acc, gps.v_acc, gps.s_acc
            nav.gps_time = gps_time
        if baro is not None:
            pz += min(1.0, max(dt, 0.05) / 0.5) * (float(baro.altitude) - pz)
        nav.position = (px, py, pz)
        nav.velocity = (vx, vy, vz)
        nav.angular_rate = est.gyro
        nav.specific_force = est.accel
        nav.speed = vx * math.cos(nav.heading) + vy * math.sin(nav.heading)
        nav.valid = True

    # ---------------------------------------------------------------------------------------
    # sending

    def _send(self, msg: Any) -> None:
        """Send a pymavlink message object (the rare replies; telemetry uses ``_send_fields``),
        advancing the sequence number as ``mav.send`` does."""
        mav = self.mav
        try:
            data = msg.pack(mav)
        except (ValueError, TypeError, OverflowError, AttributeError, KeyError, struct.error):
            self.stats["malformed"] += 1
            return
        mav.seq = (mav.seq + 1) % 256
        mav.total_packets_sent += 1
        mav.total_bytes_sent += len(data)
        self._write(data)

    def _send_fields(self, layout: codec.MessageLayout, *values: Any) -> None:
        """Send one message from its field values in constructor order: the bytes ``mav.send``
        would write (:mod:`companion.link.codec`, sequence number advanced), without the
        object."""
        try:
            data = layout.encode(self.mav, *values)
        except (ValueError, TypeError, OverflowError, AttributeError, KeyError, struct.error):
            self.stats["malformed"] += 1
            return
        self._write(data)

    def _write(self, data: bytes) -> None:
        self.stats["tx_messages"] += 1
        try:
            self.endpoint.send_bytes(data)
        except OSError:
            self.stats["malformed"] += 1

    def statustext(self, now: float, severity: int, text: str) -> None:
        """Send a STATUSTEXT (at most 50 characters) and record it in ``statustexts``."""
        self.statustexts.append((now, severity, text))
        self._send_fields(_LAYOUT[mavlink.MAVLINK_MSG_ID_STATUSTEXT], severity,
                          text[:50].encode("ascii", "replace"))

    def _time_boot_ms(self, now: float) -> int:
        return int(max(0.0, now - self.boot_time) * 1000.0) & 0xFFFFFFFF

    def _geodetic(self, enu: Vec3) -> tuple[float, float, float]:
        x, y, z = enu
        return self.geo.to_geodetic(float(x), float(y), float(z))

    def send_now(self, msgid: int, now: float) -> bool:
        """Send message ``msgid`` once; False when this vehicle cannot produce it."""
        entry = self._builder_map.get(msgid)
        if entry is None:
            return False
        layout, build = entry
        self._send_fields(layout, *build(now))
        return True

    def _builders(self) -> dict[int, tuple[codec.MessageLayout, Any]]:
        """Message id -> (its wire layout, the method giving its field values at ``now``)."""
        builders = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self._msg_heartbeat,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self._msg_sys_status,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self._msg_global_position_int,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self._msg_local_position_ned,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self._msg_attitude,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: self._msg_gps_raw_int,
            mavlink.MAVLINK_MSG_ID_SCALED_IMU: self._msg_scaled_imu,
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self._msg_servo_output_raw,
            mavlink.MAVLINK_MSG_ID_RC_CHANNELS: self._msg_rc_channels,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self._msg_home_position,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self._msg_autopilot_version,
            mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self._msg_gps_global_origin,
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: self._msg_system_time,
        }
        return {msgid: (_LAYOUT[msgid], build) for msgid, build in builders.items()}

    def _base_mode(self) -> int:
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if self.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        if self.kind == "rover":
            if self.mode == modes.ROVER_MANUAL:
                base |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            elif self.mode == modes.ROVER_GUIDED:
                base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED | \
                    mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            else:
                base |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
        elif self.kind == "copter":
            base |= mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED | \
                mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
            if self.mode in (COPTER_GUIDED, COPTER_BRAKE):
                base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
        else:
            base |= mavlink.MAV_MODE_FLAG_MANUAL_INPUT_ENABLED
        return base

    def _system_status(self) -> int:
        if self.crashed:
            return mavlink.MAV_STATE_EMERGENCY
        if self.override_failsafe and self.armed:
            return mavlink.MAV_STATE_CRITICAL
        return mavlink.MAV_STATE_ACTIVE if self.armed else mavlink.MAV_STATE_STANDBY

    # Builders: each returns the message's field values in its constructor order.

    def _msg_heartbeat(self, now: float) -> tuple:
        return (self._mav_type, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, self._base_mode(),
                self.mode, self._system_status(), 3)

    def _battery(self) -> tuple[int, int, int]:
        cap = max(self.params["BATT_CAPACITY"], 1.0)
        remaining = int(max(0.0, 100.0 * (1.0 - self.consumed_mah / cap)))
        volt = self.params["BATT_NOM_VOLT"] * (0.9 + 0.1 * remaining / 100.0)
        current = self.params["BATT_CURR_A"] if self.armed else 0.1
        return int(volt * 1000), int(current * 100), remaining

    def _sensor_flags(self, now: float) -> tuple[int, int, int]:
        """SYS_STATUS (present, enabled, health), as ArduPilot's
        ``GCS::update_sensor_status_flags``: GEOFENCE healthy while the (absent) fence has not
        failed; PREARM_CHECK present, enabled when ARMING_CHECK is not 0, and then healthy
        when armed or when the pre-arm checks pass."""
        present = _SENSOR_BITS | _PREARM
        enabled = _SENSOR_BITS
        health = _SENSOR_BITS | _GEOFENCE
        if self.params["ARMING_CHECK"] != 0:
            enabled |= _PREARM
            if self.armed or self._prearm_failure(now) is None:
                health |= _PREARM
        return present, enabled, health

    def _msg_sys_status(self, now: float) -> tuple:
        mv, ca, rem = self._battery()
        rx = self.stats["rx_messages"] + self.stats["malformed"]
        drop = int(10000 * self.stats["malformed"] / rx) if rx else 0
        return (*self._sensor_flags(now), 200, mv, ca, rem, min(drop, 10000),
                min(self.stats["malformed"], 65535), 0, 0, 0, 0)

    def _msg_system_time(self, now: float) -> tuple:
        """SYSTEM_TIME as ArduPilot's ``send_system_time``: the RTC's UTC (0 until a 3-D GPS
        fix has set it, then running on: the simulated GPS keeps ``gps_epoch_s + now``) and
        time_boot_ms."""
        if not self._rtc_set and self.nav.valid \
                and self.nav.gps_fix >= mavlink.GPS_FIX_TYPE_3D_FIX:
            self._rtc_set = True
        unix_us = int(round((self.gps_epoch_s + now) * 1e6)) if self._rtc_set else 0
        return (unix_us, self._time_boot_ms(now))

    def _msg_global_position_int(self, now: float) -> tuple:
        nav = self.nav
        px, py, pz = nav.position
        lat, lon, alt = self.geo.to_geodetic(px, py, pz)
        home_z = float(self.home[2]) if self.home is not None else 0.0
        hdg = math.degrees(heading_to_ned_yaw(nav.heading)) % 360.0
        ve, vn, vu = nav.velocity
        return (self._time_boot_ms(now), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                round((pz - home_z) * 1000), _clip_i16(vn * 100), _clip_i16(ve * 100),
                _clip_i16(-vu * 100), round(hdg * 100) % 36000)

    def _msg_local_position_ned(self, now: float) -> tuple:
        px, py, pz = self.nav.position
        ve, vn, vu = self.nav.velocity
        return (self._time_boot_ms(now), py, px, -pz, vn, ve, -vu)

    def _msg_attitude(self, now: float) -> tuple:
        nav = self.nav
        p, q, r = nav.angular_rate
        return (self._time_boot_ms(now), nav.roll, nav.pitch, heading_to_ned_yaw(nav.heading),
                p, q, r)

    def _msg_gps_raw_int(self, now: float) -> tuple:
        """GPS_RAW_INT as ``AP_GPS::send_mavlink_gps_raw`` fills it: eph / epv the HDOP / VDOP
        times 100, h_acc / v_acc / vel_acc the receiver's 1-sigma accuracies in mm (mm/s)."""
        nav = self.nav
        lat, lon, alt = self._geodetic(nav.gps_position)
        ve, vn, _ = nav.gps_velocity
        ground = math.hypot(ve, vn)
        cog = (math.degrees(math.atan2(ve, vn)) % 360.0) if ground > 0.2 \
            else (math.degrees(heading_to_ned_yaw(nav.heading)) % 360.0)
        alt_mm = int(round(alt * 1000))
        return (int(nav.gps_time * 1e6), nav.gps_fix, int(round(lat * 1e7)),
                int(round(lon * 1e7)), alt_mm, _u16(nav.gps_hdop * 100), _u16(nav.gps_vdop * 100),
                int(round(ground * 100)), int(round(cog * 100)) % 36000, nav.gps_satellites,
                alt_mm, _u32(nav.gps_h_acc * 1000), _u32(nav.gps_v_acc * 1000),
                _u32(nav.gps_s_acc * 1000), 0, 0)

    def _msg_scaled_imu(self, now: float) -> tuple:
        nav = self.nav
        ax, ay, az = nav.specific_force
        gx, gy, gz = nav.angular_rate
        mx, my, mz = _enu_to_body_frd(*_EARTH_FIELD_ENU, nav.roll, nav.pitch, nav.heading)
        scaled = (ax / GRAVITY * 1000.0, ay / GRAVITY * 1000.0, az / GRAVITY * 1000.0,
                  gx * 1000.0, gy * 1000.0, gz * 1000.0, mx * 1000.0, my * 1000.0, mz * 1000.0)
        return (self._time_boot_ms(now), *_clip_i16_all(scaled), 3500)

    def _msg_servo_output_raw(self, now: float) -> tuple:
        outputs = self.outputs
        if len(outputs) == 16:
            # outputs holds channels 1-16 from the start (and only ever gains values there).
            vals = _SERVO_CHANNELS(outputs)
        else:
            vals = [outputs.get(ch, 0) for ch in range(1, 17)]
        return (int(max(0.0, now - self.boot_time) * 1e6) & 0xFFFFFFFF, 0,
                *[v if type(v) is int and 0 <= v <= 65535 else min(max(int(v), 0), 65535)
                  for v in vals])

    def _msg_rc_channels(self, now: float) -> tuple:
        return (self._time_boot_ms(now), NUM_CHANNELS,
                *self.rc.raw_values(now, self._override_timeout()), 255)

    def _home(self) -> Vec3:
        """Home (ENU): where the vehicle booted or last armed."""
        return self.home if self.home is not None else self.nav.position

    def _msg_home_position(self, now: float) -> tuple:
        home = self._home()
        lat, lon, alt = self._geodetic(home)
        e, n, u = (float(v) for v in home)
        return (int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), n, e, -u,
                (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, int(max(0.0, now - self.boot_time) * 1e6))

    def _msg_gps_global_origin(self, now: float) -> tuple:
        lat, lon, alt = self.origin
        return (int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                int(max(0.0, now - self.boot_time) * 1e6))

    def _msg_autopilot_version(self, now: float) -> tuple:
        return (_CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, (0,) * 8, (0,) * 8, (0,) * 8, 0, 0,
                self.sysid, (0,) * 18)


#: message type -> handler of the services answered only when addressed to this vehicle
_SERVICES = {
    "FILE_TRANSFER_PROTOCOL": SimVehicle._handle_ftp,
    "MISSION_REQUEST_LIST": SimVehicle._handle_mission,
    "MISSION_REQUEST_INT": SimVehicle._handle_mission,
    "MISSION_REQUEST": SimVehicle._handle_mission,
    "MISSION_COUNT": SimVehicle._handle_mission,
    "MISSION_CLEAR_ALL": SimVehicle._handle_mission,
}


Autopilot = SimVehicle
