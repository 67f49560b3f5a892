"""SimVehicle: one simulated vehicle (physics model + sensors) with its emulated autopilot.

The autopilot speaks MAVLink 2 (pymavlink's ardupilotmega dialect) on a byte endpoint
(``send_bytes`` / ``recv_bytes``, see :mod:`sitl.autopilot.link`), so the lockstep world runs it
over in-memory pipes and ``sitl vehicle`` over UDP. Time is always passed in: the caller runs
:meth:`SimVehicle.step` with the current (simulated or wall) time; nothing here reads a clock,
and nothing is global, so any number of vehicles share a process.

One :meth:`SimVehicle.step(now) <SimVehicle.step>` does, in order:

1. read and handle every MAVLink message waiting on the endpoint (:mod:`sitl.autopilot.receive`:
   the parsing and the dispatch table; malformed input is counted in ``stats["malformed"]`` and
   dropped);
2. compute the servo outputs from the mode, the RC overrides and the controllers (the vehicle
   kind's, :mod:`sitl.autopilot.kinds`);
3. advance the physics from the previous step to ``now`` in substeps of at most ``physics_dt``;
4. sample the sensors and refresh the navigation estimate (:mod:`sitl.autopilot.nav`);
5. detect events (override timeout or a rover's radio failsafe, GUIDED timeout, crash) and send
   STATUSTEXT for them;
6. send the telemetry messages whose interval has come (:mod:`sitl.autopilot.streams`, the
   messages :mod:`sitl.autopilot.telemetry`).

This module is the vehicle's state and what the command handlers (:mod:`sitl.autopilot.commands`)
ask of it: arming with its pre-arm checks, modes, take-off, message intervals, STATUSTEXT, and
the sending of frames. A crash reported by the model disarms (as ArduCopter's crash check).
FILE_TRANSFER_PROTOCOL is answered by :mod:`sitl.autopilot.ftp` (no files), the mission
protocol by :mod:`sitl.autopilot.mission` (home only; uploads refused with
MAV_MISSION_UNSUPPORTED).
"""

from __future__ import annotations

import math
import struct
from collections.abc import Mapping
from typing import Any

from pymavlink.dialects.v20 import ardupilotmega as mavlink

from companion.link import codec
from companion.link.geo import GeoFrame
from sitl.autopilot import modes, receive
from sitl.autopilot.copter import CopterModes
from sitl.autopilot.guided import GuidedController
from sitl.autopilot.kinds import KINDS, kind_of
from sitl.autopilot.link import ByteEndpoint
from sitl.autopilot.nav import NavEstimate, NavFilter, Vec3
from sitl.autopilot.params import COMMON_PARAMS, ParamStore
from sitl.autopilot.rc import RcOverrides
from sitl.autopilot.streams import DEFAULT_RATES_HZ, StreamScheduler
from sitl.autopilot.telemetry import LAYOUT, Telemetry
from sitl.tlog import DEFAULT_EPOCH_S

__all__ = ["Autopilot", "GeoFrame", "NavEstimate", "SimVehicle"]


class SimVehicle:
    """A simulated vehicle and the MAVLink autopilot it speaks.

    Arguments:
        model: a ``sitl.rover.Rover`` / ``sitl.heli.Helicopter`` / ``sitl.copter.Copter`` (the
            model protocol of docs/architecture.md: ``step(dt, pulses)``, ``truth``,
            ``params``).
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
        self.kind = kind or kind_of(model)
        if self.kind not in KINDS:
            raise ValueError(f"kind must be 'rover', 'heli' or 'copter', got {self.kind!r}")
        #: what this kind of vehicle does differently (:mod:`sitl.autopilot.kinds`)
        self.kind_impl = KINDS[self.kind]
        self.sysid = int(sysid)
        self.compid = int(compid)
        self.origin = tuple(float(v) for v in origin)
        self.geo = GeoFrame(*self.origin)
        self.sensors = dict(sensors or {})
        self.physics_dt = float(physics_dt)
        self.boot_time = float(start_time)
        self.gps_epoch_s = float(gps_epoch_s)
        self._t: float | None = None

        overrides: dict[str, float] = {"SYSID_THISMAV": self.sysid}
        overrides.update(self.kind_impl.model_defaults(model))
        overrides.update(params or {})
        self.params = ParamStore(COMMON_PARAMS + self.kind_impl.params, overrides)

        rates = dict(DEFAULT_RATES_HZ)
        rates.update(rates_hz or {})
        self.streams = StreamScheduler(rates)

        self.mav = mavlink.MAVLink(None, srcSystem=self.sysid, srcComponent=self.compid)
        self.mav.robust_parsing = True

        self.rc = RcOverrides()
        self.guided = GuidedController(self.kind_impl.guided_gains(self))
        self.copter = CopterModes(self.kind_impl.copter_gains(self))

        self.armed = False
        self.mode = self.kind_impl.boot_mode
        self.outputs: dict[int, int] = {ch: 1500 for ch in range(1, 17)}
        #: what the kind keeps between steps (a rover's radio failsafe and motors)
        self.rover: Any = None
        self.kind_impl.boot(self)
        self.nav = NavEstimate()
        self._nav_filter = NavFilter(self.sensors)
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
        self.telemetry = Telemetry(self)
        self._builder_map = self.telemetry.builders()

    # ---------------------------------------------------------------------------------------
    # parameters the rest reads

    def throttle_channel(self) -> int:
        return int(self.params["RCMAP_THROTTLE"])

    def steering_channel(self) -> int:
        return int(self.params["RCMAP_ROLL"])

    def override_timeout(self) -> float:
        """RC_OVERRIDE_TIME: an override lapses this long after its last value (s)."""
        return float(self.params["RC_OVERRIDE_TIME"])

    def trusted(self, sysid: int) -> bool:
        """Whether a state-changing request from ``sysid`` is taken (SYSID_ENFORCE)."""
        return self.params["SYSID_ENFORCE"] == 0 or sysid == int(self.params["SYSID_MYGCS"])

    def targets_me(self, target_system: int, target_component: int) -> bool:
        """Addressed to this vehicle (0 = broadcast); counts ``ignored_target`` when not."""
        ok = target_system in (0, self.sysid) and target_component in (0, self.compid)
        if not ok:
            self.stats["ignored_target"] += 1
        return ok

    @property
    def mode_name(self) -> str:
        """Name of the current mode."""
        return modes.mode_name(self.kind, self.mode)

    @property
    def truth(self):
        """The model's true state (for the world's traces; never sent on the wire)."""
        return self.model.truth

    def home_position(self) -> Vec3:
        """Home (ENU): where the vehicle booted or last armed."""
        return self.home if self.home is not None else self.nav.position

    def geodetic(self, enu: Vec3) -> tuple[float, float, float]:
        """(lat, lon, alt AMSL) of an ENU point around the field origin."""
        x, y, z = enu
        return self.geo.to_geodetic(float(x), float(y), float(z))

    def time_boot_ms(self, now: float) -> int:
        """Milliseconds since boot, as MAVLink's ``time_boot_ms`` (wrapping at 2^32)."""
        return int(max(0.0, now - self.boot_time) * 1000.0) & 0xFFFFFFFF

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

    def _receive(self, now: float) -> None:
        receive.receive(self, now)

    def _fast_frames(self, data: bytes, now: float) -> int:
        return receive.fast_rc_overrides(self, data, now)

    def _compute_outputs(self, now: float, dt: float) -> dict[int, int]:
        self.outputs.update(self.kind_impl.outputs(self, now, dt, self.override_timeout()))
        return dict(self.outputs)

    def _update_nav(self, now: float) -> None:
        self._nav_filter.update(self.nav, now, self.model.truth)

    def _events_before(self, now: float) -> None:
        if self.kind_impl.radio_events(self, now):
            return
        if self.rc.check_timeout(now, self.override_timeout()):
            self.override_failsafe = True
            what = self.kind_impl.override_timeout_action
            self.statustext(now, mavlink.MAV_SEVERITY_WARNING, f"RC override timeout: {what}")
        elif self.override_failsafe and self.rc.any_active(now, self.override_timeout()):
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
        self.kind_impl.events(self, now)

    # ---------------------------------------------------------------------------------------
    # CommandTarget (sitl.autopilot.commands)

    def prearm_failure(self, now: float) -> tuple[str, str] | None:
        """Why an unforced arm would be refused now, as (STATUSTEXT after "PreArm: ", reason);
        None when it would pass: crashed, or the vehicle kind's own checks (heli and copter:
        the throttle with ARMING_CHECK's RC checks; copter: a position estimate in the modes
        that need one)."""
        if self.crashed:
            return "vehicle crashed", "crashed"
        return self.kind_impl.prearm_failure(self, now)

    def arm(self, now: float, force: bool = False) -> tuple[bool, str]:
        """Arm; refused (unless forced) when a pre-arm check fails (:meth:`prearm_failure`)."""
        if self.armed:
            return True, "already armed"
        failure = None if force else self.prearm_failure(now)
        if failure is not None:
            self.statustext(now, mavlink.MAV_SEVERITY_CRITICAL, f"PreArm: {failure[0]}")
            return False, failure[1]
        self.armed = True
        self.guided.reset()
        self.kind_impl.armed_changed(self)
        self.home = self.nav.position
        self.statustext(now, mavlink.MAV_SEVERITY_INFO, "Arming motors")
        return True, ""

    def disarm(self, now: float, force: bool = False) -> tuple[bool, str]:
        """Disarm; an aircraft in the air refuses unless forced."""
        if not self.armed:
            return True, "already disarmed"
        if self.kind_impl.refuses_disarm_airborne and not force \
                and not bool(self.model.truth.on_ground):
            self.statustext(now, mavlink.MAV_SEVERITY_WARNING, "Disarm refused: in the air")
            return False, "flying"
        self.armed = False
        self.guided.reset()
        self.kind_impl.armed_changed(self)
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
            self.kind_impl.mode_entered(self, custom_mode)
            self.guided.reset()
            self.statustext(now, mavlink.MAV_SEVERITY_INFO, f"Mode {self.mode_name}")
        return True

    def takeoff(self, altitude: float, now: float) -> bool | None:
        """MAV_CMD_NAV_TAKEOFF (copter): accepted armed, in GUIDED, on the ground, for a
        positive altitude above home; None (unsupported) for a rover or heli."""
        return self.kind_impl.takeoff(self, altitude, now)

    def set_message_interval(self, msgid: int, interval_us: float) -> bool:
        """SET_MESSAGE_INTERVAL."""
        return self.streams.set_interval(msgid, interval_us)

    def send_message_interval(self, msgid: int) -> None:
        """MESSAGE_INTERVAL for ``msgid``."""
        self.send_fields(LAYOUT[mavlink.MAVLINK_MSG_ID_MESSAGE_INTERVAL],
                         msgid, self.streams.message_interval_us(msgid))

    def send_now(self, msgid: int, now: float) -> bool:
        """Send message ``msgid`` once; False when this vehicle cannot produce it."""
        entry = self._builder_map.get(msgid)
        if entry is None:
            return False
        layout, build = entry
        self.send_fields(layout, *build(now))
        return True

    def statustext(self, now: float, severity: int, text: str) -> None:
        """Send a STATUSTEXT (at most 50 characters) and record it in ``statustexts``."""
        self.statustexts.append((now, severity, text))
        self.send_fields(LAYOUT[mavlink.MAVLINK_MSG_ID_STATUSTEXT], severity,
                         text[:50].encode("ascii", "replace"))

    # ---------------------------------------------------------------------------------------
    # sending

    def send(self, msg: Any) -> None:
        """Send a pymavlink message object (the rare replies; telemetry uses ``send_fields``),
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

    def send_fields(self, layout: codec.MessageLayout, *values: Any) -> None:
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


Autopilot = SimVehicle
