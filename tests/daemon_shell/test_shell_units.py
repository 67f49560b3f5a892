"""The systemd units pass ``systemd-analyze verify`` and carry the settings the daemons rely on."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

UNITS = Path(__file__).resolve().parents[2] / "systemd"
INSTALLED_EXECUTABLE = "/opt/companion/venv/bin/companion"
ANALYZE = shutil.which("systemd-analyze")
needs_analyze = pytest.mark.skipif(
    ANALYZE is None, reason="systemd-analyze is not installed (Debian package: systemd)"
)


def executable_here() -> str:
    """The ``companion`` script of this venv (systemd-analyze checks that ExecStart exists)."""
    candidate = Path(sys.executable).parent / "companion"
    if candidate.exists():
        return str(candidate)
    found = shutil.which("companion")
    return found if found is not None else sys.executable


def staged(tmp_path: Path, extra: str = "", executable: str | None = None) -> Path:
    """Copies of the units with ExecStart pointing at an executable of this machine."""
    for unit in UNITS.glob("*.service"):
        text = unit.read_text()
        assert INSTALLED_EXECUTABLE in text, f"{unit.name}: ExecStart moved; update this test"
        text = text.replace(INSTALLED_EXECUTABLE, executable or executable_here())
        (tmp_path / unit.name).write_text(text + extra)
    return tmp_path


def verify(*paths: Path) -> subprocess.CompletedProcess[str]:
    return subprocess.run(
        [ANALYZE, "verify", "--man=no", *map(str, paths)],
        capture_output=True, text=True, timeout=60, cwd=paths[0].parent,
    )


def mentions_units(result: subprocess.CompletedProcess[str], directory: Path) -> list[str]:
    lines = (result.stdout + result.stderr).splitlines()
    return [x for x in lines if "companion-" in x or str(directory) in x]


@needs_analyze
def test_units_verify_clean(tmp_path):
    d = staged(tmp_path)
    result = verify(d / "companion-uav.service", d / "companion-ugv@2.service")
    assert mentions_units(result, d) == [], result.stdout + result.stderr
    assert result.returncode == 0, result.stdout + result.stderr


@needs_analyze
def test_verify_would_catch_a_broken_unit(tmp_path):
    d = staged(tmp_path, extra="[Service]\nWatchdogSecs=5\n", executable="/nonexistent/companion")
    result = verify(d / "companion-ugv@3.service")
    problems = mentions_units(result, d)
    assert any("WatchdogSecs" in x for x in problems)
    assert any("/nonexistent/companion" in x for x in problems)


def settings(unit: Path) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for line in unit.read_text().splitlines():
        m = re.match(r"^([A-Za-z]+)=(.*)$", line)
        if m:
            out.setdefault(m.group(1), []).append(m.group(2))
    return out


def seconds(value: str) -> float:
    m = re.fullmatch(r"(\d+)(s|min)?", value)
    assert m, value
    return int(m.group(1)) * (60 if m.group(2) == "min" else 1)


@pytest.mark.parametrize("name", ["companion-uav.service", "companion-ugv@.service"])
def test_unit_settings(name):
    s = settings(UNITS / name)
    one = {k: v[-1] for k, v in s.items()}
    assert one["Type"] == "notify" and one["NotifyAccess"] == "main"
    assert one["Restart"] == "on-failure" and seconds(one["RestartSec"]) >= 1
    assert 2 <= seconds(one["WatchdogSec"]) <= 30
    assert one["User"] == "companion" and "dialout" in one["SupplementaryGroups"].split()
    for key in ("NoNewPrivileges", "ProtectHome", "PrivateTmp"):
        assert one[key] == "yes", key
    assert one["ProtectSystem"] == "strict"
    assert one["StateDirectory"] == "companion" and one["LogsDirectory"] == "companion"
    assert one["ReadOnlyPaths"] == "/etc/companion"
    assert set(one["RestrictAddressFamilies"].split()) == {"AF_INET", "AF_INET6", "AF_UNIX"}
    assert one["DevicePolicy"] == "closed"
    assert {"char-ttyS rw", "char-ttyUSB rw", "char-ttyACM rw"} <= set(s["DeviceAllow"])
    assert one["ExecStart"].startswith(INSTALLED_EXECUTABLE)


def test_uav_may_take_long_enough_to_land_and_ugv_config_per_instance():
    uav = {k: v[-1] for k, v in settings(UNITS / "companion-uav.service").items()}
    ugv = {k: v[-1] for k, v in settings(UNITS / "companion-ugv@.service").items()}
    assert seconds(uav["TimeoutStopSec"]) >= 120
    assert uav["ExecStart"].endswith("uav --config /etc/companion/uav.yaml")
    assert ugv["ExecStart"].endswith("ugv --config /etc/companion/ugv-%i.yaml")
    assert seconds(ugv["TimeoutStopSec"]) >= 10
