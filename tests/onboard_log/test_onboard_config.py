"""``logging.onboard`` in the daemon configs (companion/config/common.py): the defaults and
the problems a bad value gives, as ``file:line: field: problem``."""

from __future__ import annotations

from pathlib import Path

import pytest

import companion.config.ugv  # noqa: F401  (registers kind: ugv)
from companion.config import ConfigErrors, load

REPO = Path(__file__).resolve().parents[2]


def with_logging(tmp_path: Path, block: str) -> Path:
    """configs/fleet/ugv-2.yaml with its ``logging:`` block replaced (paths made absolute)."""
    text = (REPO / "configs" / "fleet" / "ugv-2.yaml").read_text()
    text = text.replace("../formation/", f"{REPO / 'configs' / 'formation'}/")
    head, _, _ = text.partition("logging:")
    path = tmp_path / "ugv-2.yaml"
    path.write_text(head + block)
    return path


def test_defaults_log_to_the_systemd_directory_in_32_mb_parts(tmp_path):
    cfg = load(with_logging(tmp_path, "logging:\n  level: INFO\n")).config
    onboard = cfg.logging.onboard
    assert (onboard.enabled, onboard.directory) == (True, None)
    assert (onboard.max_file_mb, onboard.max_total_mb) == (32.0, 1024.0)


def test_a_relative_directory_is_the_configs(tmp_path):
    block = "logging:\n  onboard: {directory: logs, max_file_mb: 2, max_total_mb: 2}\n"
    cfg = load(with_logging(tmp_path, block)).config
    assert cfg.logging.onboard.directory == tmp_path / "logs"


@pytest.mark.parametrize(("block", "field", "message"), [
    ("logging:\n  onboard:\n    max_file_mb: 8\n    max_total_mb: 4\n",
     "logging.onboard.max_total_mb", "must be >= max_file_mb (8) (got 4)"),
    ("logging:\n  onboard:\n    max_file_mb: 0\n", "logging.onboard.max_file_mb", ">= 0.001"),
    ("logging:\n  onboard:\n    enabled: maybe\n", "logging.onboard.enabled", ""),
    ("logging:\n  onboard:\n    max_size_mb: 4\n", "logging.onboard.max_size_mb",
     "unknown key"),
])
def test_bad_values_name_file_line_and_field(tmp_path, block, field, message):
    path = with_logging(tmp_path, block)
    with pytest.raises(ConfigErrors) as got:
        load(path)
    text = "\n".join(str(e) for e in got.value.errors)
    assert f"{path.name}:" in text and f" {field}: " in text and message in text, text
    line = block.splitlines().index(next(ln for ln in block.splitlines()
                                         if field.rsplit(".", 1)[1] in ln))
    first = len(path.read_text().splitlines()) - len(block.splitlines()) + 1
    assert f":{first + line}:" in text, text
