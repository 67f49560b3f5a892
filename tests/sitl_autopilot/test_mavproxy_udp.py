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
import re
import signal
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest
from ap_helpers import free_udp_port

pytest.importorskip("MAVProxy")

SYSID = 7
HOME = (47.397742, 8.545594, 488.0)

# kind: (HEARTBEAT.type, boot mode, a mode to change to (custom_mode), the mode to go back to)
VEHICLES = {
    "rover": (10, "MANUAL", ("GUIDED", 15), "MANUAL"),  # MAV_TYPE_GROUND_ROVER, Rover modes
    "heli": (4, "STABILIZE", ("ACRO", 1), "STABILIZE"),  # MAV_TYPE_HELICOPTER, Copter modes
}


class Console:
    """A process's merged stdout/stderr, collected by a thread; wait for a regex with a deadline.

    Raw reads, not lines: MAVProxy's prompt (``MANUAL> ``) has no newline.
    """

    def __init__(self, proc: subprocess.Popen) -> None:
        self.proc = proc
        self.text = ""
        self.cond = threading.Condition()
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self) -> None:
        fd = self.proc.stdout.fileno()
        while True:
            data = os.read(fd, 4096)
            if not data:
                break
            with self.cond:
                self.text += data.decode("utf-8", "replace")
                self.cond.notify_all()
        with self.cond:
            self.cond.notify_all()

    def mark(self) -> int:
        with self.cond:
            return len(self.text)

    def send(self, line: str) -> int:
        """Type ``line``; the position in the output from which its answer is looked for."""
        pos = self.mark()
        self.proc.stdin.write((line + "\n").encode())
        self.proc.stdin.flush()
        return pos

    def wait(self, pattern: str, since: int = 0, timeout: float = 5.0) -> re.Match:
        """First match of ``pattern`` in the output from ``since``; fails after ``timeout`` s."""
        rx = re.compile(pattern, re.MULTILINE)
        end = time.monotonic() + timeout
        with self.cond:
            while True:
                m = rx.search(self.text, since)
                if m is not None:
                    return m
                left = end - time.monotonic()
                if left <= 0 or (self.proc.poll() is not None and not self.thread.is_alive()):
                    pytest.fail(f"MAVProxy never printed /{pattern}/ within {timeout} s; "
                                f"its output from there:\n{self.text[since:][-3000:]}")
                self.cond.wait(min(left, 0.2))

    def ask(self, line: str, pattern: str, timeout: float = 5.0) -> re.Match:
        return self.wait(pattern, self.send(line), timeout)


def _start(cmd: list[str], cwd: Path, env: dict[str, str], **kw) -> subprocess.Popen:
    # A session of its own: stopping it reaches whatever it forked, and only that.
    return subprocess.Popen(cmd, cwd=cwd, env=env, start_new_session=True, **kw)


def _stop(proc: subprocess.Popen | None) -> None:
    if proc is None or proc.poll() is not None:
        return
    for sig, grace in ((signal.SIGTERM, 3.0), (signal.SIGKILL, 3.0)):
        try:
            os.killpg(proc.pid, sig)
        except ProcessLookupError:
            return
        try:
            proc.wait(timeout=grace)
            return
        except subprocess.TimeoutExpired:
            continue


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
        # As ArduPilot SITL does: the vehicle sends to the ground station's UDP port. A rover
        # without RC would be in radio failsafe (FS_THR_ENABLE, test_rover_failsafe.py).
        extra = ["--param", "FS_THR_ENABLE=0"] if kind == "rover" else []
        vehicle = _start([sys.executable, "-m", "sitl.cli", "vehicle", "--model", kind,
                          "--sysid", str(SYSID), "--mavlink", f"udpout:127.0.0.1:{port}",
                          "--home", ",".join(map(str, HOME)), *extra],
                         Path(__file__).resolve().parents[2], env,
                         stdout=vehicle_log, stderr=subprocess.STDOUT)
        mavproxy = _start([sys.executable, "-m", "MAVProxy.mavproxy",
                           f"--master=udpin:127.0.0.1:{port}", f"--state-basedir={tmp_path}",
                           f"--logfile={tmp_path / 'mav.tlog'}"],
                          tmp_path, env, stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                          stderr=subprocess.STDOUT)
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
        _stop(mavproxy)
        _stop(vehicle)
        vehicle_log.close()
