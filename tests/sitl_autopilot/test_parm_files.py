"""configs/ardupilot/*.parm: MAVProxy's ``param load`` takes every line against the emulated
vehicle (a real ``sitl vehicle`` process on UDP, MAVProxy as in test_mavproxy_udp.py), and the
truck's file meets what the UGV companion checks at start-up
(companion/daemons/autopilot_params.py)."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest
from ap_helpers import REPO, free_udp_port
from mavproxy_helpers import Console, start, start_mavproxy, stop

from companion.config import load
from companion.daemons.autopilot_params import ugv_expectations

PARM_DIR = REPO / "configs" / "ardupilot"
FILES = {"rover": PARM_DIR / "rover-emaxx.parm", "heli": PARM_DIR / "heli-maxi-joker.parm"}


def read_parm(path: Path) -> dict[str, float]:
    """NAME VALUE lines of a MAVProxy parameter file, comments (#) left out."""
    out: dict[str, float] = {}
    for line in path.read_text().splitlines():
        text = line.split("#", 1)[0].strip()
        if text:
            name, value = text.replace(",", " ").split()
            out[name] = float(value)
    return out


def test_the_truck_file_meets_the_companions_start_up_check():
    import companion.config.ugv  # noqa: F401  (registers kind: ugv)

    values = read_parm(FILES["rover"])
    cfg = load(REPO / "configs" / "fleet" / "ugv-2.yaml").config
    failing = [(e.param, values.get(e.param), e.expected) for e in ugv_expectations(cfg)
               if e.param not in values or not e.ok(values[e.param])]
    assert failing == []


@pytest.mark.e2e
@pytest.mark.timeout(45)
@pytest.mark.parametrize("kind", ["rover", "heli"])
def test_mavproxy_param_load_takes_every_line(kind, tmp_path):
    """MAVProxy (pymavlink mavparm.MAVParmDict.load): each NAME must be one the vehicle sent
    ("Unknown parameter" otherwise), each set is answered; after a fresh download the vehicle
    holds the file's values."""
    wanted = read_parm(FILES[kind])
    port = free_udp_port()
    env = {k: v for k, v in os.environ.items() if k != "DISPLAY"}
    env.update(HOME=str(tmp_path), PYTHONUNBUFFERED="1")
    vehicle = mavproxy = None
    vehicle_log = (tmp_path / "vehicle.out").open("wb")
    try:
        vehicle = start([sys.executable, "-m", "sitl.cli", "vehicle", "--model", kind,
                          "--sysid", "7", "--mavlink", f"udpout:127.0.0.1:{port}"],
                         REPO, env, stdout=vehicle_log, stderr=subprocess.STDOUT)
        mavproxy = start_mavproxy(port, tmp_path, env)
        con = Console(mavproxy)
        con.wait(r"\bReceived \d+ parameters$", timeout=20)
        since = con.send(f"param load {FILES[kind]}")
        loaded = con.wait(r"Loaded (\d+) parameters from .+ \(changed (\d+)\)$", since, 20)
        assert "Unknown parameter" not in con.text[since:]
        assert int(loaded[1]) == len(wanted)
        since = con.send("param fetch")
        con.wait(r"\bReceived \d+ parameters$", since, timeout=10)
        saved = tmp_path / "after.parm"
        con.ask(f"param save {saved}", rf"Saved \d+ parameters to {saved}")
        held = read_parm(saved)
        assert {k: held.get(k) for k in wanted} == pytest.approx(wanted)
    finally:
        if mavproxy is not None:
            try:
                mavproxy.stdin.close()
                mavproxy.wait(timeout=3)
            except (OSError, subprocess.TimeoutExpired):
                pass
        stop(mavproxy)
        stop(vehicle)
        vehicle_log.close()
