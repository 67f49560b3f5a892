"""MAVSDK (native 4.x binding) connects over UDP on loopback to a simulated rover and heli and
sees a normal ArduPilot vehicle: position, attitude, armed state and flight mode."""

from __future__ import annotations

import math
import threading
import time

import pytest
from ap_helpers import ORIGIN, free_udp_port, make_model
from pymavlink import mavutil

from sitl.autopilot import MavConnectionEndpoint, SimVehicle
from sitl.vehicle_main import RealTimeRunner

mavsdk = pytest.importorskip("mavsdk")
telemetry = pytest.importorskip("mavsdk.plugins.telemetry.telemetry")
action = pytest.importorskip("mavsdk.plugins.action.action")


class _Latest:
    """Latest value of each MAVSDK subscription, with a wait."""

    def __init__(self) -> None:
        self.values: dict[str, object] = {}
        self.cond = threading.Condition()

    def setter(self, key):
        def cb(value, _user_data):
            with self.cond:
                self.values[key] = value
                self.cond.notify_all()
        return cb

    def wait_for(self, pred, timeout: float = 5.0) -> bool:
        end = time.monotonic() + timeout
        with self.cond:
            while not pred(self.values):
                left = end - time.monotonic()
                if left <= 0:
                    return False
                self.cond.wait(left)
        return True


@pytest.fixture
def sdk_and_vehicle(request):
    kind = request.param
    port = free_udp_port()
    config = mavsdk.Configuration.create_manual(255, 190, True)
    sdk = mavsdk.Mavsdk(config)
    assert sdk.add_any_connection(f"udpin://127.0.0.1:{port}") == mavsdk.ConnectionResult.SUCCESS
    endpoint = MavConnectionEndpoint(f"udpout:127.0.0.1:{port}", source_system=5)
    # No RC is meant: a rover's radio failsafe would hold it at 1.5 s and a heli would refuse
    # to arm ("RC not found"; test_rover_failsafe.py, test_heli_failsafe.py).
    params = {"FS_THR_ENABLE": 0}
    vehicle = SimVehicle(make_model(kind), endpoint, sysid=5, origin=ORIGIN, params=params)
    runner = RealTimeRunner(vehicle, rate_hz=100).start(duration=30.0)
    try:
        yield kind, sdk, vehicle
    finally:
        runner.stop()
        endpoint.close()
        sdk.destroy()


@pytest.mark.e2e
@pytest.mark.timeout(40)
@pytest.mark.parametrize("sdk_and_vehicle", ["rover", "heli"], indirect=True)
def test_mavsdk_sees_a_normal_vehicle(sdk_and_vehicle):
    kind, sdk, vehicle = sdk_and_vehicle
    system = sdk.first_autopilot(10.0)
    assert system is not None and system.get_system_id() == 5
    assert system.autopilot_type() == mavsdk.Autopilot.ARDUPILOT
    tel = telemetry.Telemetry(system)
    latest = _Latest()
    tel.subscribe_position(latest.setter("position"))
    tel.subscribe_attitude_euler(latest.setter("attitude"))
    tel.subscribe_armed(latest.setter("armed"))
    tel.subscribe_flight_mode(latest.setter("mode"))
    assert latest.wait_for(lambda v: {"position", "attitude", "armed", "mode"} <= v.keys())
    pos = latest.values["position"]
    assert pos.latitude_deg == pytest.approx(ORIGIN[0], abs=1e-6)
    assert pos.longitude_deg == pytest.approx(ORIGIN[1], abs=1e-6)
    assert pos.absolute_altitude_m == pytest.approx(ORIGIN[2], abs=0.05)
    att = latest.values["attitude"]
    assert att.yaw_deg == pytest.approx(90.0, abs=0.5)  # models start facing east
    assert abs(att.roll_deg) < 1 and abs(att.pitch_deg) < 1
    assert latest.values["armed"] is False
    expected_mode = telemetry.FlightMode.MANUAL if kind == "rover" else \
        telemetry.FlightMode.STABILIZED
    assert latest.values["mode"] == expected_mode

    act = action.Action(system)
    act.arm()
    assert latest.wait_for(lambda v: v.get("armed") is True)
    assert vehicle.armed
    if kind == "rover":
        # Drive on pymavlink overrides from the same GCS id; MAVSDK sees the position move.
        gcs = mavutil.mavlink_connection(f"udpout:127.0.0.1:{_port_of(vehicle)}",
                                         source_system=255, source_component=191)
        try:
            end = time.monotonic() + 2.0
            while time.monotonic() < end:
                gcs.mav.rc_channels_override_send(5, 1, 1500, 65535, 1700, 65535, 65535, 65535,
                                                  65535, 65535)
                time.sleep(0.1)
        finally:
            gcs.close()
        assert latest.wait_for(lambda v: _east_m(v["position"]) > 1.0)
    act.disarm()
    assert latest.wait_for(lambda v: v.get("armed") is False)


def _port_of(vehicle: SimVehicle) -> int:
    return vehicle.endpoint.conn.port.getsockname()[1]


def _east_m(pos) -> float:
    return math.radians(pos.longitude_deg - ORIGIN[1]) * 6378137.0 * math.cos(
        math.radians(ORIGIN[0]))
