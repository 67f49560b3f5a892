"""Every subcommand that reads a config turns a bad one into ``file:line: field: problem`` on
stderr and exit 2, as ``companion check`` does (on stdout: the problems are its report), never
a traceback.

The configs are the repository's own, installed into a temporary directory with
``companion config install`` (the scenario with every file it references), then broken one field
at a time. The commands run as real processes from the venv, in that directory, so the file
names in the errors are relative to it.
"""

from __future__ import annotations

from pathlib import Path

import pytest
from cli_helpers import CONFIGS, replace_line, run

#: the issue's example: below drive.behind_speed_mps 0.6 m/s (the default; the fleet file's
#: null, the lateral limit's loop speed, is set back to it in the broken file)
SLOW_TRUCK = "max_speed_mps: 0.5"


@pytest.fixture(scope="module")
def tree(tmp_path_factory: pytest.TempPathFactory) -> dict[str, object]:
    """A config tree with one broken file of each kind; its broken lines by name."""
    root = tmp_path_factory.mktemp("bad-configs")
    done = run("companion", "config", "install",
               CONFIGS / "scenarios" / "field-experiment.yaml", root, cwd=root)
    assert done.returncode == 0, done.stderr
    lines: dict[str, object] = {"root": root}
    lines["fleet"] = replace_line(root / "fleet" / "ugv-2.yaml", "max_speed_mps:", SLOW_TRUCK)
    lines["drive"] = replace_line(root / "fleet" / "ugv-2.yaml", "behind_speed_mps:",
                                  "behind_speed_mps: 0.6")
    uav = root / "fleet" / "bad-uav.yaml"
    uav.write_text((root / "fleet" / "uav-1.yaml").read_text())
    lines["uav"] = replace_line(uav, "idle:", "idle: 1950")
    model = root / "vehicles" / "bad-emaxx.yaml"
    model.write_text((root / "vehicles" / "emaxx.yaml").read_text())
    lines["model"] = replace_line(model, "wheelbase_m:", "wheelbase_m: -1")
    syntax = root / "fleet" / "syntax.yaml"
    syntax.write_text("kind: ugv\nrole: beta\nvehicle: {sysid: 2\n")
    (root / "campaign.yaml").write_text(
        "kind: campaign\nname: bad\nscenario: field-experiment.yaml\n"
        "seeds: {first: 1, count: 1}\n")
    return lines


def _cases() -> list[tuple[str, tuple[str, ...], str, str]]:
    """(id, command line, bad file, key of its line in ``tree``)."""
    return [
        ("companion-check", ("companion", "check", "fleet/ugv-2.yaml"), "fleet/ugv-2.yaml",
         "drive"),
        ("companion-check-syntax", ("companion", "check", "fleet/syntax.yaml"),
         "fleet/syntax.yaml", "syntax"),
        ("companion-ugv", ("companion", "ugv", "--config", "fleet/ugv-2.yaml"),
         "fleet/ugv-2.yaml", "drive"),
        ("companion-ugv-syntax", ("companion", "ugv", "--config", "fleet/syntax.yaml"),
         "fleet/syntax.yaml", "syntax"),
        ("companion-uav", ("companion", "uav", "--config", "fleet/bad-uav.yaml"),
         "fleet/bad-uav.yaml", "uav"),
        ("companion-config-install",
         ("companion", "config", "install", "fleet/ugv-2.yaml", "installed/"),
         "fleet/ugv-2.yaml", "drive"),
        # a run that starts after all (the config no longer bad) ends within its 2 s
        ("sitl-run", ("sitl", "run", "field-experiment.yaml", "--out", "out",
                      "--duration", "2"),
         "fleet/ugv-2.yaml", "drive"),
        ("sitl-run-realtime",
         ("sitl", "run", "field-experiment.yaml", "--realtime", "--out", "out",
          "--duration", "2"),
         "fleet/ugv-2.yaml", "drive"),
        ("sitl-sweep-scenario",
         ("sitl", "sweep", "field-experiment.yaml", "--seeds", "1", "--workers", "1"),
         "fleet/ugv-2.yaml", "drive"),
        ("sitl-sweep-campaign", ("sitl", "sweep", "campaign.yaml", "--workers", "1"),
         "fleet/ugv-2.yaml", "drive"),
        ("sitl-vehicle",
         ("sitl", "vehicle", "--model", "rover", "--mavlink", "udpout:127.0.0.1:9",
          "--config", "vehicles/bad-emaxx.yaml", "--duration", "1"),
         "vehicles/bad-emaxx.yaml", "model"),
        ("sitl-vehicle-syntax",
         ("sitl", "vehicle", "--model", "rover", "--mavlink", "udpout:127.0.0.1:9",
          "--config", "fleet/syntax.yaml", "--duration", "1"),
         "fleet/syntax.yaml", "syntax"),
    ]


@pytest.mark.parametrize(("command", "bad_file", "line_key"),
                         [pytest.param(c, f, k, id=i) for i, c, f, k in _cases()])
def test_a_bad_config_is_a_file_line_error_and_exit_2(
        tree: dict[str, object], command: tuple[str, ...], bad_file: str, line_key: str) -> None:
    root = tree["root"]
    assert isinstance(root, Path)
    done = run(*command, cwd=root)
    line = 4 if line_key == "syntax" else tree[line_key]
    assert done.returncode == 2, (done.stdout, done.stderr)
    # companion check's problems are its report (stdout); every other command's go to stderr
    errors = done.stdout if command[1] == "check" else done.stderr
    assert f"{bad_file}:{line}: " in errors
    assert "Traceback" not in done.stderr + done.stdout


def test_the_slow_truck_names_the_field_and_the_bound(tree: dict[str, object]) -> None:
    root = tree["root"]
    assert isinstance(root, Path)
    done = run("sitl", "run", "field-experiment.yaml", "--out", "out", cwd=root)
    first = done.stderr.splitlines()[0]
    assert first == (f"fleet/ugv-2.yaml:{tree['drive']}: drive.behind_speed_mps: "
                     "must be <= max_speed_mps (0.5)")
