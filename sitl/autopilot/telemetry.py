"""The emulated autopilot's telemetry: every message it sends on a schedule or on request.

:class:`Telemetry` gives the field values of each message at ``now``, in its constructor order,
from what the vehicle believes (its :class:`~sitl.autopilot.nav.NavEstimate`: the sensor readings
through the navigation filter, or the truth without sensors) and its state (armed, mode, RC,
outputs, battery): HEARTBEAT, SYS_STATUS, GLOBAL_POSITION_INT, LOCAL_POSITION_NED, ATTITUDE,
GPS_RAW_INT, SCALED_IMU, SERVO_OUTPUT_RAW, RC_CHANNELS, SYSTEM_TIME, and on request
HOME_POSITION, AUTOPILOT_VERSION, GPS_GLOBAL_ORIGIN. :data:`LAYOUT` holds the wire layouts of
everything the autopilot sends (:mod:`companion.link.codec`), replies included.

Geodetic positions come from ENU around the field ``origin``, exactly on WGS-84
(``companion.link.geo.GeoFrame``); LOCAL_POSITION_NED is relative to that origin (the EKF
origin). SYS_STATUS's sensor bits follow ArduPilot's ``GCS::update_sensor_status_flags``: the
simulated sensors are present, enabled and healthy; MAV_SYS_STATUS_GEOFENCE is healthy whenever
the fence has not failed (there is no fence: not present, not enabled, never failed), so a ground
station sees no breach; MAV_SYS_STATUS_PREARM_CHECK is always present, enabled while
ARMING_CHECK is not 0, and then healthy when armed or when an arm request would pass the pre-arm
checks (MAVSDK's "armable"). SYSTEM_TIME carries the GPS's UTC once it has had a 3-D fix
(ArduPilot's RTC is set from GPS; 0 before), ``gps_epoch_s`` being the Unix time of simulated
time 0. AUTOPILOT_VERSION does not claim MAV_PROTOCOL_CAPABILITY_FTP (:mod:`sitl.autopilot.ftp`
serves no files).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from operator import itemgetter
from typing import TYPE_CHECKING, Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link import codec
from sitl.autopilot.guided import heading_to_ned_yaw
from sitl.autopilot.nav import GRAVITY, enu_to_body_frd
from sitl.autopilot.rc import NUM_CHANNELS

if TYPE_CHECKING:
    from sitl.autopilot.vehicle import SimVehicle

__all__ = ["FLIGHT_SW_VERSION", "LAYOUT", "Telemetry"]

FLIGHT_SW_VERSION = (4 << 24) | (5 << 16) | (0 << 8) | 255  # "4.5.0 official"
# Earth magnetic field for SCALED_IMU's magnetometer, NED gauss (mid-latitude Europe).
EARTH_FIELD_NED_GAUSS = (0.21, 0.01, 0.43)
_EARTH_FIELD_ENU = (EARTH_FIELD_NED_GAUSS[1], EARTH_FIELD_NED_GAUSS[0], -EARTH_FIELD_NED_GAUSS[2])
_SERVO_CHANNELS = itemgetter(*range(1, 17))

_SENSOR_BITS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
                | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG
                | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
                | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_MOTOR_OUTPUTS
                | mavlink.MAV_SYS_STATUS_AHRS | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
_PREARM = mavlink.MAV_SYS_STATUS_PREARM_CHECK
_GEOFENCE = mavlink.MAV_SYS_STATUS_GEOFENCE

#: wire layouts of the ardupilotmega messages this autopilot sends, by id (companion.link.codec)
LAYOUT = {msgid: codec.layout(mavlink, msgid) for msgid in (
    mavlink.MAVLINK_MSG_ID_HEARTBEAT, mavlink.MAVLINK_MSG_ID_SYS_STATUS,
    mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
    mavlink.MAVLINK_MSG_ID_ATTITUDE, mavlink.MAVLINK_MSG_ID_GPS_RAW_INT,
    mavlink.MAVLINK_MSG_ID_SCALED_IMU, mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW,
    mavlink.MAVLINK_MSG_ID_RC_CHANNELS, mavlink.MAVLINK_MSG_ID_HOME_POSITION,
    mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION, mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
    mavlink.MAVLINK_MSG_ID_STATUSTEXT, mavlink.MAVLINK_MSG_ID_COMMAND_ACK,
    mavlink.MAVLINK_MSG_ID_TIMESYNC, mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL,
    mavlink.MAVLINK_MSG_ID_SYSTEM_TIME)}

#: AUTOPILOT_VERSION.capabilities: not MAV_PROTOCOL_CAPABILITY_FTP (no file server, :mod:`.ftp`)
_CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2
                 | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_FLOAT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED)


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


class Telemetry:
    """The telemetry of one vehicle (``SimVehicle``), message by message."""

    def __init__(self, vehicle: SimVehicle) -> None:
        self.vehicle = vehicle
        #: whether the RTC has been set from a 3-D GPS fix (SYSTEM_TIME)
        self._rtc_set = False

    def builders(self) -> dict[int, tuple[codec.MessageLayout, Any]]:
        """Message id -> (its wire layout, the method giving its field values at ``now``)."""
        builders = {
            mavlink.MAVLINK_MSG_ID_HEARTBEAT: self.msg_heartbeat,
            mavlink.MAVLINK_MSG_ID_SYS_STATUS: self.msg_sys_status,
            mavlink.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: self.msg_global_position_int,
            mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED: self.msg_local_position_ned,
            mavlink.MAVLINK_MSG_ID_ATTITUDE: self.msg_attitude,
            mavlink.MAVLINK_MSG_ID_GPS_RAW_INT: self.msg_gps_raw_int,
            mavlink.MAVLINK_MSG_ID_SCALED_IMU: self.msg_scaled_imu,
            mavlink.MAVLINK_MSG_ID_SERVO_OUTPUT_RAW: self.msg_servo_output_raw,
            mavlink.MAVLINK_MSG_ID_RC_CHANNELS: self.msg_rc_channels,
            mavlink.MAVLINK_MSG_ID_HOME_POSITION: self.msg_home_position,
            mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION: self.msg_autopilot_version,
            mavlink.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN: self.msg_gps_global_origin,
            mavlink.MAVLINK_MSG_ID_SYSTEM_TIME: self.msg_system_time,
        }
        return {msgid: (LAYOUT[msgid], build) for msgid, build in builders.items()}

    def _base_mode(self) -> int:
        v = self.vehicle
        base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
        if v.armed:
            base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        return base | v.kind_impl.mode_flags(v)

    def _system_status(self) -> int:
        v = self.vehicle
        if v.crashed:
            return mavlink.MAV_STATE_EMERGENCY
        if v.override_failsafe and v.armed:
            return mavlink.MAV_STATE_CRITICAL
        return mavlink.MAV_STATE_ACTIVE if v.armed else mavlink.MAV_STATE_STANDBY

    # Builders: each returns the message's field values in its constructor order.

    def msg_heartbeat(self, now: float) -> tuple:
        v = self.vehicle
        return (v.kind_impl.mav_type, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, self._base_mode(),
                v.mode, self._system_status(), 3)

    def _battery(self) -> tuple[int, int, int]:
        v = self.vehicle
        cap = max(v.params["BATT_CAPACITY"], 1.0)
        remaining = int(max(0.0, 100.0 * (1.0 - v.consumed_mah / cap)))
        volt = v.params["BATT_NOM_VOLT"] * (0.9 + 0.1 * remaining / 100.0)
        current = v.params["BATT_CURR_A"] if v.armed else 0.1
        return int(volt * 1000), int(current * 100), remaining

    def _sensor_flags(self, now: float) -> tuple[int, int, int]:
        """SYS_STATUS (present, enabled, health), as ArduPilot's
        ``GCS::update_sensor_status_flags``: GEOFENCE healthy while the (absent) fence has not
        failed; PREARM_CHECK present, enabled when ARMING_CHECK is not 0, and then healthy
        when armed or when the pre-arm checks pass."""
        v = self.vehicle
        present = _SENSOR_BITS | _PREARM
        enabled = _SENSOR_BITS
        health = _SENSOR_BITS | _GEOFENCE
        if v.params["ARMING_CHECK"] != 0:
            enabled |= _PREARM
            if v.armed or v.prearm_failure(now) is None:
                health |= _PREARM
        return present, enabled, health

    def msg_sys_status(self, now: float) -> tuple:
        v = self.vehicle
        mv, ca, rem = self._battery()
        rx = v.stats["rx_messages"] + v.stats["malformed"]
        drop = int(10000 * v.stats["malformed"] / rx) if rx else 0
        return (*self._sensor_flags(now), 200, mv, ca, rem, min(drop, 10000),
                min(v.stats["malformed"], 65535), 0, 0, 0, 0)

    def msg_system_time(self, now: float) -> tuple:
        """SYSTEM_TIME as ArduPilot's ``send_system_time``: the RTC's UTC (0 until a 3-D GPS
        fix has set it, then running on: the simulated GPS keeps ``gps_epoch_s + now``) and
        time_boot_ms."""
        v = self.vehicle
        if not self._rtc_set and v.nav.valid \
                and v.nav.gps_fix >= mavlink.GPS_FIX_TYPE_3D_FIX:
            self._rtc_set = True
        unix_us = int(round((v.gps_epoch_s + now) * 1e6)) if self._rtc_set else 0
        return (unix_us, v.time_boot_ms(now))

    def msg_global_position_int(self, now: float) -> tuple:
        v = self.vehicle
        nav = v.nav
        px, py, pz = nav.position
        lat, lon, alt = v.geo.to_geodetic(px, py, pz)
        home_z = float(v.home[2]) if v.home is not None else 0.0
        hdg = math.degrees(heading_to_ned_yaw(nav.heading)) % 360.0
        ve, vn, vu = nav.velocity
        return (v.time_boot_ms(now), round(lat * 1e7), round(lon * 1e7), round(alt * 1000),
                round((pz - home_z) * 1000), _clip_i16(vn * 100), _clip_i16(ve * 100),
                _clip_i16(-vu * 100), round(hdg * 100) % 36000)

    def msg_local_position_ned(self, now: float) -> tuple:
        v = self.vehicle
        px, py, pz = v.nav.position
        ve, vn, vu = v.nav.velocity
        return (v.time_boot_ms(now), py, px, -pz, vn, ve, -vu)

    def msg_attitude(self, now: float) -> tuple:
        v = self.vehicle
        nav = v.nav
        p, q, r = nav.angular_rate
        return (v.time_boot_ms(now), nav.roll, nav.pitch, heading_to_ned_yaw(nav.heading),
                p, q, r)

    def msg_gps_raw_int(self, now: float) -> tuple:
        """GPS_RAW_INT as ``AP_GPS::send_mavlink_gps_raw`` fills it: eph / epv the HDOP / VDOP
        times 100, h_acc / v_acc / vel_acc the receiver's 1-sigma accuracies in mm (mm/s)."""
        v = self.vehicle
        nav = v.nav
        lat, lon, alt = v.geodetic(nav.gps_position)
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

    def msg_scaled_imu(self, now: float) -> tuple:
        v = self.vehicle
        nav = v.nav
        ax, ay, az = nav.specific_force
        gx, gy, gz = nav.angular_rate
        mx, my, mz = enu_to_body_frd(*_EARTH_FIELD_ENU, nav.roll, nav.pitch, nav.heading)
        scaled = (ax / GRAVITY * 1000.0, ay / GRAVITY * 1000.0, az / GRAVITY * 1000.0,
                  gx * 1000.0, gy * 1000.0, gz * 1000.0, mx * 1000.0, my * 1000.0, mz * 1000.0)
        return (v.time_boot_ms(now), *_clip_i16_all(scaled), 3500)

    def msg_servo_output_raw(self, now: float) -> tuple:
        v = self.vehicle
        outputs = v.outputs
        if len(outputs) == 16:
            # outputs holds channels 1-16 from the start (and only ever gains values there).
            vals = _SERVO_CHANNELS(outputs)
        else:
            vals = [outputs.get(ch, 0) for ch in range(1, 17)]
        return (int(max(0.0, now - v.boot_time) * 1e6) & 0xFFFFFFFF, 0,
                *[v if type(v) is int and 0 <= v <= 65535 else min(max(int(v), 0), 65535)
                  for v in vals])

    def msg_rc_channels(self, now: float) -> tuple:
        v = self.vehicle
        return (v.time_boot_ms(now), NUM_CHANNELS,
                *v.rc.raw_values(now, v.override_timeout()), 255)

    def msg_home_position(self, now: float) -> tuple:
        v = self.vehicle
        home = v.home_position()
        lat, lon, alt = v.geodetic(home)
        e, n, u = (float(v) for v in home)
        return (int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)), n, e, -u,
                (1.0, 0.0, 0.0, 0.0), 0.0, 0.0, 0.0, int(max(0.0, now - v.boot_time) * 1e6))

    def msg_gps_global_origin(self, now: float) -> tuple:
        v = self.vehicle
        lat, lon, alt = v.origin
        return (int(round(lat * 1e7)), int(round(lon * 1e7)), int(round(alt * 1000)),
                int(max(0.0, now - v.boot_time) * 1e6))

    def msg_autopilot_version(self, now: float) -> tuple:
        v = self.vehicle
        return (_CAPABILITIES, FLIGHT_SW_VERSION, 0, 0, 0, (0,) * 8, (0,) * 8, (0,) * 8, 0, 0,
                v.sysid, (0,) * 18)
