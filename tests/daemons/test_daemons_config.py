"""The daemons refuse a broken config before opening anything (exit 2, file:line: field)."""

from __future__ import annotations

import socket
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from companion.daemons.shell import with_state_timestamp
from sitl.realtime import free_udp_ports, rewrite_config

REPO = Path(__file__).resolve().parents[2]
FLEET = REPO / "configs" / "fleet"


def _listen(port: int) -> socket.socket:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", port))
    s.settimeout(1.0)
    return s


def _received_nothing(sock: socket.socket) -> bool:
    try:
        sock.recv(4096)
    except TimeoutError:
        return True
    return False


def _run(kind: str, config: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "companion.cli", kind, "--config", str(config)],
                          capture_output=True, text=True, timeout=60)


@pytest.mark.parametrize("kind,source", [("ugv", "ugv-2.yaml"), ("uav", "uav-1.yaml")])
def test_broken_config_exits_2_naming_file_line_field_and_opens_no_link(tmp_path, kind, source):
    vehicle_port, bus_port, radio_port = free_udp_ports(3)
    config = rewrite_config(FLEET / source, tmp_path / source, vehicle_port=vehicle_port,
                            bus_port=bus_port, radio_port=radio_port)
    lines = config.read_text().splitlines()
    rate = next(i for i, line in enumerate(lines) if line.startswith("loop_rate_hz:"))
    lines[rate] = "loop_rate_hz: -5"
    lines.append("no_such_section: 1")
    config.write_text("\n".join(lines) + "\n")
    vehicle_side, radio_side = _listen(vehicle_port), _listen(radio_port)
    try:
        result = _run(kind, config)
        assert result.returncode == 2
        assert f"{config}:{rate + 1}: loop_rate_hz:" in result.stderr
        assert f"{config}:{len(lines)}: no_such_section:" in result.stderr
        assert "refusing to start: 2 problems" in result.stderr
        assert result.stdout == ""  # no structured log: it never got as far as starting
        assert _received_nothing(vehicle_side) and _received_nothing(radio_side)
    finally:
        vehicle_side.close()
        radio_side.close()
    # the bus port was never bound by the daemon: it is free for us (no SO_REUSEADDR here)
    _listen(bus_port).close()


def test_config_of_the_other_kind_is_refused(tmp_path):
    result = _run("ugv", FLEET / "uav-1.yaml")
    assert result.returncode == 2
    assert "uav-1.yaml:4: kind: must be 'ugv' for this daemon (got 'uav')" in result.stderr


def test_unusable_key_file_is_a_config_error(tmp_path):
    data = yaml.safe_load((FLEET / "ugv-2.yaml").read_text())
    key = tmp_path / "fleet.key"
    key.write_text("00" * 32)
    key.chmod(0o644)
    data["links"]["bus"]["signing"] = {"key_file": str(key), "link_id": 2}
    data["formation"]["file"] = str(REPO / "configs" / "formation" / "table1.yaml")
    config = tmp_path / "ugv.yaml"
    config.write_text(yaml.safe_dump(data, sort_keys=False))
    result = _run("ugv", config)
    assert result.returncode == 2
    assert "links.bus.signing.key_file:" in result.stderr and "chmod 600" in result.stderr


def test_missing_config_file():
    result = _run("uav", REPO / "no-such-config.yaml")
    assert result.returncode == 2 and "no-such-config.yaml: file not found" in result.stderr


def test_signing_timestamps_go_to_the_state_directory_under_systemd(tmp_path):
    from companion.config import load_config

    cfg = load_config(FLEET / "ugv-2.yaml")
    assert with_state_timestamp(cfg, {}) is cfg
    moved = with_state_timestamp(cfg, {"STATE_DIRECTORY": str(tmp_path)})
    assert moved.links.bus.signing.timestamp_file == tmp_path / "signing-2.ts"
    assert moved.links.bus.signing.passphrase == cfg.links.bus.signing.passphrase
