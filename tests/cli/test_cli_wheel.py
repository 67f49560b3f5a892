"""The wheel works outside the repository: built with ``pip wheel --no-deps`` from a copy of the
working tree, installed into a fresh venv in a temporary directory, it runs ``sitl vehicle``
with its packaged default vehicle models (no ``--config``) and reports its version.

The fresh venv gets this venv's site-packages on its path (one ``.pth`` line) instead of
downloading the dependencies again; only the wheel itself is installed into it, and the test
checks that ``sitl`` and its vehicle models are imported from there, not from the checkout.
Building needs setuptools from the package registry (pip's build isolation).
"""

from __future__ import annotations

import shutil
import subprocess
import sys
import sysconfig
from pathlib import Path

import pytest
from cli_helpers import REPO, run

from companion.version import version

pytestmark = pytest.mark.e2e

#: what the wheel is built from (the working tree as it is, not only what is committed)
SOURCES = ("companion", "sitl", "configs", "pyproject.toml", "setup.py", "README.md")


def _pip(*args: str | Path, timeout: float = 240.0) -> None:
    subprocess.run([sys.executable, "-m", "pip", "--disable-pip-version-check", "-q",
                    *map(str, args)], check=True, timeout=timeout)


@pytest.fixture(scope="module")
def fresh_venv(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The bin directory of a new venv holding only the freshly built wheel."""
    root = tmp_path_factory.mktemp("wheel")
    tree = root / "src"
    tree.mkdir()
    ignore = shutil.ignore_patterns("__pycache__", "*.pyc")
    for name in SOURCES:
        source = REPO / name
        if source.is_dir():
            shutil.copytree(source, tree / name, ignore=ignore)
        else:
            shutil.copy2(source, tree / name)
    _pip("wheel", "--no-deps", "-w", root / "dist", tree)
    [wheel] = (root / "dist").glob("hybrid_swarm-*.whl")
    venv = root / "venv"
    subprocess.run([sys.executable, "-m", "venv", "--without-pip", venv], check=True)
    python = venv / "bin" / "python"
    purelib = subprocess.run(
        [python, "-c", "import sysconfig; print(sysconfig.get_paths()['purelib'])"],
        check=True, capture_output=True, text=True).stdout.strip()
    Path(purelib, "dependencies-from-the-test-venv.pth").write_text(
        sysconfig.get_paths()["purelib"] + "\n")
    _pip("--python", python, "install", "--no-deps", wheel)
    return venv / "bin"


def test_the_wheel_runs_sitl_vehicle_outside_the_repo(fresh_venv: Path, tmp_path: Path) -> None:
    where = subprocess.run(
        [fresh_venv / "python", "-c",
         "import sitl.vehicle_main as v; print(v.__file__); print(v.DEFAULT_CONFIGS['rover'])"],
        cwd=tmp_path, check=True, capture_output=True, text=True).stdout.split()
    venv = fresh_venv.parent
    assert all(Path(p).is_relative_to(venv) for p in where), where
    assert Path(where[1]).is_file()

    assert run("sitl", "vehicle", "--help", cwd=tmp_path, bin_dir=fresh_venv).returncode == 0
    for model in ("rover", "heli"):
        done = run("sitl", "vehicle", "--model", model, "--mavlink", "udpout:127.0.0.1:9",
                   "--duration", "1", "--speedup", "4", cwd=tmp_path, bin_dir=fresh_venv)
        assert done.returncode == 0, done.stderr
        assert f"sitl vehicle: {model} sysid 1 on udpout:127.0.0.1:9" in done.stdout
        assert "ran 1.0 s simulated" in done.stdout


def test_the_wheel_reports_its_version(fresh_venv: Path, tmp_path: Path) -> None:
    for command in ("companion", "sitl"):
        done = run(command, "--version", cwd=tmp_path, bin_dir=fresh_venv)
        assert done.returncode == 0
        assert done.stdout == f"{command} (hybrid-swarm) {version()}\n"


def test_the_wheel_installs_configs_from_its_package_data(fresh_venv: Path,
                                                         tmp_path: Path) -> None:
    data = subprocess.run(
        [fresh_venv / "python", "-c",
         "from companion.config.defaults import config_dir; print(config_dir())"],
        cwd=tmp_path, check=True, capture_output=True, text=True).stdout.strip()
    assert Path(data).is_relative_to(fresh_venv.parent)
    done = run("companion", "config", "install", Path(data) / "fleet" / "uav-1.yaml",
               tmp_path / "etc", cwd=tmp_path, bin_dir=fresh_venv)
    assert done.returncode == 0, done.stderr
    assert run("companion", "check", tmp_path / "etc", cwd=tmp_path,
               bin_dir=fresh_venv).returncode == 0
