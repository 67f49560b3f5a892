"""``sitl vehicle``: the real-time shell on a real UDP connection (loopback)."""

from __future__ import annotations

import threading
import time

import pytest
from pymavlink import mavutil

from sitl.vehicle_main import build_parser, main


def _listener():
    conn = mavutil.mavlink_connection("udpin:127.0.0.1:0", source_system=255,
                                      source_component=190)
    return conn, conn.port.getsockname()[1]


@pytest.mark.e2e
@pytest.mark.timeout(30)
@pytest.mark.parametrize("model,mav_type", [("rover", 10), ("heli", 4)])
def test_sitl_vehicle_runs_and_answers(model, mav_type, capsys):
    gcs, port = _listener()
    result: list[int] = []
    thread = threading.Thread(target=lambda: result.append(main([
        "--model", model, "--sysid", "7", "--mavlink", f"udpout:127.0.0.1:{port}",
        "--home", "47.0,8.0,500", "--duration", "3", "--speedup", "2", "--rate", "100"])))
    thread.start()
    try:
        hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=5)
        assert hb is not None and hb.type == mav_type and hb.get_srcSystem() == 7
        gcs.target_system, gcs.target_component = 7, 1
        # RC first: a heli refuses to arm without it (AP_Arming_Copter, "RC not found");
        # the pad's pulses: collective minimum, ESC idle (interlock off)
        gcs.mav.rc_channels_override_send(7, 1, 1000, 1000, 1000, 1500, 65535, 65535, 65535,
                                          1000)
        time.sleep(0.3)
        gcs.mav.command_long_send(7, 1, mavutil.mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 0,
                                  1, 0, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=5)
        assert ack is not None and ack.result == mavutil.mavlink.MAV_RESULT_ACCEPTED
        end = time.monotonic() + 5
        armed = False
        while time.monotonic() < end and not armed:
            hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=1)
            armed = hb is not None and bool(hb.base_mode & 128)
        assert armed
        pos = gcs.recv_match(type="GLOBAL_POSITION_INT", blocking=True, timeout=5)
        # Within the GPS model's bias of the home (1e-7 degrees is about 1 cm).
        assert pos.lat == pytest.approx(47.0e7, abs=800)
        assert pos.lon == pytest.approx(8.0e7, abs=1200)
    finally:
        thread.join(timeout=10)
        gcs.close()
    assert result == [0]
    out = capsys.readouterr().out
    assert f"{model} sysid 7" in out and "ran 3.0 s simulated" in out


def test_sitl_vehicle_rejects_bad_arguments(capsys):
    assert main(["--model", "rover", "--sysid", "0", "--mavlink", "udpout:127.0.0.1:9"]) == 2
    assert main(["--model", "rover", "--mavlink", "udpout:127.0.0.1:9",
                 "--param", "NO_SUCH=1"]) == 2
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--model", "rover", "--mavlink", "x", "--home", "95,1"])
    with pytest.raises(SystemExit):
        build_parser().parse_args(["--model", "tank", "--mavlink", "x"])
