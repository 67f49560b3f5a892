"""``companion config install``: docs/deployment.md's configuration steps, followed as written
into an empty directory, give configs that ``companion check`` passes there; the references are
rewritten on their own lines, an edited install is never overwritten silently, and a bad
source writes nothing.
"""

from __future__ import annotations

import grp
import os
import re
import shlex
import stat
from pathlib import Path

import pytest
from cli_helpers import CONFIGS, REPO, replace_line, run

from companion.config.install import InstallError, plan
from companion.config.loader import load_document

DEPLOYMENT = REPO / "docs" / "deployment.md"


def documented_installs() -> list[list[str]]:
    """The ``companion config install`` command lines of docs/deployment.md (continuation
    lines joined), split into words."""
    text = DEPLOYMENT.read_text().replace("\\\n", " ")
    lines = [line.strip() for line in text.splitlines()]
    return [shlex.split(line) for line in lines
            if re.match(r"\S*/companion config install ", line)]


def as_here(words: list[str], etc: Path) -> list[str]:
    """A documented command line (without its program) with the vehicle's paths mapped to this
    checkout and ``etc``, and ``--group companion`` given the current user's group (there is no
    companion user here)."""
    out = [word.replace("/opt/companion/src/", f"{REPO}/").replace("/etc/companion", str(etc))
           for word in words[1:]]
    out[out.index("--group") + 1] = grp.getgrgid(os.getgid()).gr_name
    return out


def test_the_documented_steps_install_configs_that_check_passes(tmp_path: Path) -> None:
    commands = documented_installs()
    assert len(commands) == 2, "deployment.md installs one truck and the helicopter"
    etc = tmp_path / "etc-companion"
    for words in commands:
        assert words[0] == "/opt/companion/venv/bin/companion"
        done = run("companion", *as_here(words, etc), cwd=tmp_path)
        assert done.returncode == 0, done.stderr
    installed = sorted(p.relative_to(etc).as_posix() for p in etc.rglob("*") if p.is_file())
    assert installed == ["formation/table1.yaml", "fuzzy/maxi-joker.yaml", "uav.yaml",
                         "ugv-2.yaml"]
    for path in etc.rglob("*"):
        mode = stat.S_IMODE(path.stat().st_mode)
        assert mode == (0o750 if path.is_dir() else 0o640), path
        assert path.stat().st_gid == os.getgid()
    for target in ("ugv-2.yaml", "uav.yaml", "."):
        done = run("companion", "check", etc / target, cwd=tmp_path)
        assert done.returncode == 0, done.stdout

    # the documented edit for the field: the fleet key instead of the simulator's passphrase
    key = etc / "fleet.key"
    key.write_text("ab" * 32)
    key.chmod(0o400)
    replace_line(etc / "ugv-2.yaml", "passphrase:", f"key_file: {key}")
    done = run("companion", "check", etc / "ugv-2.yaml", cwd=tmp_path)
    assert done.returncode == 0, done.stdout


def test_references_are_rewritten_on_their_lines_and_the_rest_kept(tmp_path: Path) -> None:
    source = CONFIGS / "fleet" / "uav-1.yaml"
    done = run("companion", "config", "install", source, tmp_path, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    before = source.read_text().splitlines()
    after = (tmp_path / "uav-1.yaml").read_text().splitlines()
    changed = [(a, b) for a, b in zip(before, after, strict=True) if a != b]
    assert changed == [
        ("  roll_pitch: ../fuzzy/maxi-joker.yaml", "  roll_pitch: fuzzy/maxi-joker.yaml"),
        ("  collective: ../fuzzy/maxi-joker.yaml", "  collective: fuzzy/maxi-joker.yaml"),
        ("  yaw: ../fuzzy/maxi-joker.yaml", "  yaw: fuzzy/maxi-joker.yaml"),
        ("  file: ../formation/table1.yaml", "  file: formation/table1.yaml"),
    ]
    assert "formation.file -> formation/table1.yaml" in done.stdout


def test_flow_style_and_quoted_references_are_rewritten(tmp_path: Path) -> None:
    src = tmp_path / "src"
    (src / "fleet").mkdir(parents=True)
    (src / "shapes").mkdir()
    (src / "shapes" / "ring.yaml").write_text((CONFIGS / "formation" / "table1.yaml").read_text())
    text = (CONFIGS / "fleet" / "ugv-2.yaml").read_text()
    text = text.replace("formation:\n  file: ../formation/table1.yaml",
                        "formation: {file: '../shapes/ring.yaml'}  # ../shapes/ring.yaml")
    (src / "fleet" / "truck.yaml").write_text(text)
    [config, shape] = plan([src / "fleet" / "truck.yaml"], tmp_path / "dest")
    assert shape.target == tmp_path / "dest" / "shapes" / "ring.yaml"
    assert "formation: {file: 'shapes/ring.yaml'}  # shapes/ring.yaml\n" in config.text
    assert config.rewritten == (("formation.file", "shapes/ring.yaml"),)


def test_an_edited_install_is_kept_unless_forced(tmp_path: Path) -> None:
    source = CONFIGS / "fleet" / "ugv-2.yaml"
    assert run("companion", "config", "install", source, tmp_path, cwd=tmp_path).returncode == 0
    replace_line(tmp_path / "ugv-2.yaml", "loop_rate_hz:", "loop_rate_hz: 25")
    edited = (tmp_path / "ugv-2.yaml").read_text()
    again = run("companion", "config", "install", source, tmp_path, cwd=tmp_path)
    assert again.returncode == 1
    assert "ugv-2.yaml: exists and differs" in again.stderr and "--force" in again.stderr
    assert (tmp_path / "ugv-2.yaml").read_text() == edited
    forced = run("companion", "config", "install", "--force", source, tmp_path, cwd=tmp_path)
    assert forced.returncode == 0, forced.stderr
    assert "loop_rate_hz: 20" in (tmp_path / "ugv-2.yaml").read_text()
    assert "unchanged formation/table1.yaml" in forced.stdout


def test_an_invalid_source_writes_nothing(tmp_path: Path) -> None:
    bad = tmp_path / "ugv.yaml"
    bad.write_text((CONFIGS / "fleet" / "ugv-2.yaml").read_text().replace(
        "file: ../formation/table1.yaml", f"file: {CONFIGS / 'formation' / 'table1.yaml'}"))
    line = replace_line(bad, "sysid: 2", "sysid: 0")
    done = run("companion", "config", "install", bad, tmp_path / "dest", cwd=tmp_path)
    assert done.returncode == 2
    assert done.stderr.startswith(f"ugv.yaml:{line}: vehicle.sysid: must be >= 1")
    assert not (tmp_path / "dest").exists()


def test_two_files_for_one_target_are_refused(tmp_path: Path) -> None:
    other = tmp_path / "elsewhere"
    other.mkdir()
    (other / "ugv-2.yaml").write_text((CONFIGS / "fleet" / "ugv-3.yaml").read_text().replace(
        "../formation/table1.yaml", str(CONFIGS / "formation" / "table1.yaml")))
    with pytest.raises(InstallError, match="would be installed there"):
        plan([CONFIGS / "fleet" / "ugv-2.yaml", other / "ugv-2.yaml"], tmp_path / "dest")


def test_absolute_paths_are_left_as_written(tmp_path: Path) -> None:
    table = CONFIGS / "formation" / "table1.yaml"
    source = tmp_path / "ugv.yaml"
    source.write_text((CONFIGS / "fleet" / "ugv-2.yaml").read_text().replace(
        "../formation/table1.yaml", str(table)))
    [only] = plan([source], tmp_path / "dest")
    assert only.text == source.read_text() and only.rewritten == ()
    assert load_document(source).data["formation"]["file"] == str(table)


def test_the_command_is_listed_with_its_help(tmp_path: Path) -> None:
    assert "config" in run("companion", "--help", cwd=tmp_path).stdout
    done = run("companion", "config", "install", "--help", cwd=tmp_path)
    assert done.returncode == 0 and "SRC [SRC ...] DEST" in done.stdout
