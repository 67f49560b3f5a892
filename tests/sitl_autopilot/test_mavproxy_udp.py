"""MAVProxy, the ground station of the field team, connects to ``sitl vehicle`` (a simulated rover
and heli, each a real process) over UDP on loopback and sees a normal ArduPilot vehicle.

MAVProxy runs as a real process in its interactive mode with stdin a pipe (``--non-interactive``
and ``--daemon`` do not read stdin at all) and stdout unbuffered; the test types commands and
polls what MAVProxy prints (including its prompt, which is the flight mode it decoded from the
vehicle's HEARTBEAT) with a deadline. MAVProxy runs with its defaults: it first asks for the
parameters by MAVLink FTP (``@PARAM/param.pck``), the emulation NAKs that at once (FileNotFound)
and MAVProxy falls back to PARAM_REQUEST_LIST, so the download completes within a few seconds.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from pathlib import Path

import pytest
from ap_helpers import free_udp_port
from mavproxy_helpers import Console, start, start_mavproxy, stop

pytest.importorskip("MAVProxy")

SYSID = 7
HOME = (47.397742, 8.545594, 488.0)

# kind: (HEARTBEAT.type, boot mode, a mode to change to (custom_mode), the mode to go back to)
VEHICLES = {
    "rover": (10, "MANUAL", ("GUIDED", 15), "MANUAL"),  # MAV_TYPE_GROUND_ROVER, Rover modes
    "heli": (4, "STABILIZE", ("ACRO", 1), "STABILIZE"),  # MAV_TYPE_HELICOPTER, Copter modes
}


@pytest.mark.e2e
@pytest.mark.timeout(45)
@pytest.mark.parametrize("kind", ["rover", "heli"])
def test_mavproxy_sees_a_normal_vehicle(kind, tmp_path):
    mav_type, boot_mode, (new_mode, new_number), back_mode = VEHICLES[kind]
    port = free_udp_port()
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(HOME=str(tmp_path), PYTHONUNBUFFERED="1")  # no ~/.mavinit.scr, no ~/.mavproxy
    vehicle = mavproxy = None
    vehicle_log = (tmp_path / "vehicle.out").open("wb")
    try:
        # As ArduPilot SITL does: the vehicle sends to the ground station's UDP port. Without
        # RC a rover would be in radio failsafe and a heli would refuse to arm ("RC not found",
        # FS_THR_ENABLE; test_rover_failsafe.py, test_heli_failsafe.py): no RC is meant here.
        extra = ["--param", "FS_THR_ENABLE=0"]
        vehicle = start([sys.executable, "-m", "sitl.cli", "vehicle", "--model", kind,
                          "--sysid", str(SYSID), "--mavlink", f"udpout:127.0.0.1:{port}",
                          "--home", ",".join(map(str, HOME)), *extra],
                         Path(__file__).resolve().parents[2], env,
                         stdout=vehicle_log, stderr=subprocess.STDOUT)
        mavproxy = start_mavproxy(port, tmp_path, env)
        con = Console(mavproxy)

        # Vehicle detected, its boot mode decoded from HEARTBEAT.custom_mode.
        con.wait(rf"Detected vehicle {SYSID}:1 on link 0$", timeout=15)
        detected = time.monotonic()
        con.wait(rf"online system {SYSID}$")
        con.wait(rf"{boot_mode}> ")
        con.wait(rf"(?<!AP: )\bMode {boot_mode}$")  # announced from HEARTBEAT
        hb = con.ask("status HEARTBEAT", r"HEARTBEAT \{type : (\d+), autopilot : (\d+), "
                     r"base_mode : (\d+), custom_mode : (\d+), system_status : (\d+)")
        assert int(hb[1]) == mav_type
        assert int(hb[2]) == 3  # MAV_AUTOPILOT_ARDUPILOTMEGA
        assert int(hb[3]) & 1 and not int(hb[3]) & 128  # custom mode, disarmed
        assert int(hb[5]) == 3  # MAV_STATE_STANDBY

        # Parameter download complete (MAVProxy fetches the whole list on connection): FTP
        # refused at once, PARAM_REQUEST_LIST then, well before FTP's ~10 s of retries.
        count = int(con.wait(r"\bReceived (\d+) parameters$", timeout=10)[1])
        assert time.monotonic() - detected < 5.0
        saved = con.wait(rf"\bSaved {count} parameters to (.+)$")[1]
        assert len(Path(saved.strip()).read_text().splitlines()) == count
        con.ask("param show SYSID_MYGCS", r"SYSID_MYGCS\s+255(\.0+)?\s*$")
        con.ask("param show SYSID_THISMAV", rf"SYSID_THISMAV\s+{SYSID}(\.0+)?\s*$")

        # Position and GPS status.
        gps = con.ask("status GPS_RAW_INT", r"GPS_RAW_INT \{time_usec : \d+, fix_type : (\d+), "
                      r"lat : (-?\d+), lon : (-?\d+), alt : (-?\d+)")
        assert int(gps[1]) >= 3  # 3D fix
        assert int(gps[2]) == pytest.approx(HOME[0] * 1e7, abs=1000)  # ~10 cm per 100
        assert int(gps[3]) == pytest.approx(HOME[1] * 1e7, abs=1500)
        assert int(gps[4]) == pytest.approx(HOME[2] * 1e3, abs=2000)
        pos = con.ask("status GLOBAL_POSITION_INT",
                      r"GLOBAL_POSITION_INT \{time_boot_ms : \d+, lat : (-?\d+), lon : (-?\d+)")
        assert int(pos[1]) == pytest.approx(HOME[0] * 1e7, abs=1000)
        assert int(pos[2]) == pytest.approx(HOME[1] * 1e7, abs=1500)

        # Arm: the command is accepted and the vehicle's HEARTBEAT then says armed.
        since = con.send("arm throttle")
        con.wait(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", since)
        con.wait(r"(?<![A-Z])ARMED$", since)

        # Mode change: accepted, and the prompt (the mode in HEARTBEAT) follows.
        since = con.send(f"mode {new_mode}")
        con.wait(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", since)
        con.wait(rf"{new_mode}> ", since)
        hb = con.ask("status HEARTBEAT", r"HEARTBEAT \{type : \d+, autopilot : \d+, "
                     r"base_mode : (\d+), custom_mode : (\d+), system_status : (\d+)")
        assert int(hb[1]) & 128 and int(hb[2]) == new_number
        assert int(hb[3]) == 4  # MAV_STATE_ACTIVE
        since = con.send(f"mode {back_mode}")
        con.wait(r"Got COMMAND_ACK: DO_SET_MODE: ACCEPTED", since)
        con.wait(rf"{back_mode}> ", since)

        since = con.send("disarm")
        con.wait(r"Got COMMAND_ACK: COMPONENT_ARM_DISARM: ACCEPTED", since)
        con.wait(r"DISARMED$", since)
        assert vehicle.poll() is None, "the vehicle process died"
        # SYS_STATUS says no fence breach; ARMING_CHECK (1) says all arming checks are on.
        assert "fence breach" not in con.text
        assert "Arming checks disabled" not in con.text
    finally:
        if mavproxy is not None:
            try:
                mavproxy.stdin.close()  # EOF on its input ends MAVProxy cleanly
                mavproxy.wait(timeout=3)
            except (OSError, subprocess.TimeoutExpired):
                pass
        stop(mavproxy)
        stop(vehicle)
        vehicle_log.close()
