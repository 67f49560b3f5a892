"""``companion status`` (MAVSDK) against a real ``sitl vehicle`` process over UDP loopback."""

from __future__ import annotations

import subprocess
import sys

import pytest

from companion.status import mavsdk_url
from sitl.realtime import ManagedProcess, free_udp_ports

pytest.importorskip("mavsdk")


def test_connection_strings_become_mavsdk_urls():
    assert mavsdk_url("udpin:0.0.0.0:14550") == "udpin://0.0.0.0:14550"
    assert mavsdk_url("udpout:127.0.0.1:14551") == "udpout://127.0.0.1:14551"
    assert mavsdk_url("tcp:127.0.0.1:5760") == "tcpout://127.0.0.1:5760"
    assert mavsdk_url("/dev/ttyAMA0,921600") == "serial:///dev/ttyAMA0:921600"
    assert mavsdk_url("udpin://0.0.0.0:14550") == "udpin://0.0.0.0:14550"
    with pytest.raises(ValueError):
        mavsdk_url("nonsense")


def _status(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion.cli", "status", *args],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.e2e
@pytest.mark.timeout(90)
def test_status_of_a_simulated_heli(tmp_path):
    (port,) = free_udp_ports(1)
    vehicle = ManagedProcess("vehicle", [
        sys.executable, "-m", "sitl.cli", "vehicle", "--model", "heli", "--sysid", "9",
        "--mavlink", f"udpout:127.0.0.1:{port}", "--home", "47.0,8.0,500", "--rate", "100",
        "--duration", "60"], tmp_path)
    try:
        assert vehicle.wait_for_output(lambda s: "sitl vehicle:" in s, 20)
        result = _status(f"udpin:127.0.0.1:{port}", "--timeout", "15")
    finally:
        vehicle.stop(timeout=3)
    assert result.returncode == 0, result.stderr
    lines = dict(line.split(": ", 1) for line in result.stdout.splitlines())
    assert lines["system"].startswith("9 (ardupilot")
    assert lines["health"].split()[0] in ("ok", "NOT")
    assert "gyro=ok" in lines["health"] and "global_position=ok" in lines["health"]
    lat, lon = lines["position"].split()[1], lines["position"].split()[3]
    assert float(lat) == pytest.approx(47.0, abs=1e-4)
    assert float(lon) == pytest.approx(8.0, abs=1e-4)
    assert " alt 50" in lines["position"] or " alt 49" in lines["position"]
    assert lines["armed"] == "no"
    assert lines["mode"] == "STABILIZED"


@pytest.mark.e2e
def test_status_times_out_with_a_clear_message():
    (port,) = free_udp_ports(1)
    result = _status(f"udpin:127.0.0.1:{port}", "--timeout", "1")
    assert result.returncode == 1
    assert f"no autopilot heard on udpin://127.0.0.1:{port} within 1 s" in result.stderr
    assert _status("nonsense").returncode == 2
