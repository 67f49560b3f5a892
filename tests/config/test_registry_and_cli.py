"""Registering kinds, the ``companion check`` entry point, and line mapping under random layouts."""

from __future__ import annotations

import tempfile
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.config import (
    ConfigError,
    ConfigErrors,
    FormationConfig,
    api,
    load_as,
    load_config,
    register_kind,
)
from companion.config.check import main
from companion.config.loader import load_document
from companion.config.types import ConfigModel, PositiveFloat, SysId

HERE = Path(__file__).resolve().parent


class Marker(ConfigModel):
    """A kind registered by a test: no ``kind`` field, so the key is dropped before validation."""

    sysid: SysId
    size_m: PositiveFloat = 1.0


@pytest.fixture
def kinds(monkeypatch: pytest.MonkeyPatch) -> dict:
    """A private copy of the registry, restored after the test."""
    registry = dict(api._KINDS)
    monkeypatch.setattr(api, "_KINDS", registry)
    return registry


def test_registered_model_kind_loads_and_reports_lines(kinds: dict, tmp_path: Path) -> None:
    register_kind("marker", Marker)
    register_kind("marker", Marker)
    path = tmp_path / "m.yaml"
    path.write_text("kind: marker\nsysid: 7\n")
    assert load_config(path) == Marker(sysid=7)
    path.write_text("kind: marker\nsysid: 7\nsize_m: -2\nsise_m: 1\n")
    with pytest.raises(ConfigErrors) as info:
        load_config(path)
    assert [(e.line, e.field) for e in info.value.errors] == [(3, "size_m"), (4, "sise_m")]
    assert "(did you mean 'size_m'?); allowed: sysid, size_m" in info.value.errors[1].message


def test_registering_another_schema_under_a_taken_name_fails(kinds: dict) -> None:
    with pytest.raises(ValueError, match="already registered"):
        register_kind("formation", Marker)
    register_kind("formation", Marker, replace=True)
    assert api.get_kind("formation") is Marker


def test_registered_loader_callable(kinds: dict, tmp_path: Path) -> None:
    def load_rules(path: Path) -> str:
        if "broken" in path.read_text():
            raise ConfigError(path, 2, "controllers", "no controllers")
        return "rules"

    register_kind("test_rules", load_rules)
    good = tmp_path / "r.yaml"
    good.write_text("kind: test_rules\ncontrollers: {}\n")
    assert load_config(good) == "rules"
    bad = tmp_path / "b.yaml"
    bad.write_text("kind: test_rules\ncontrollers: broken\n")
    with pytest.raises(ConfigErrors, match="b.yaml:2: controllers: no controllers"):
        load_config(bad)


def test_unknown_kind_lists_known_kinds(tmp_path: Path) -> None:
    path = tmp_path / "x.yaml"
    path.write_text("# a fleet list\nkind: fleet\n")
    with pytest.raises(ConfigErrors) as info:
        load_config(path)
    (error,) = info.value.errors
    assert (error.line, error.field) == (2, "kind")
    assert "unknown kind 'fleet'; known kinds: " in error.message
    assert "formation, " in error.message


def test_load_as_ignores_dispatch_and_checks_kind(tmp_path: Path) -> None:
    path = tmp_path / "f.yaml"
    path.write_text((HERE / "valid" / "formation.yaml").read_text().replace("formation", "ugv"))
    with pytest.raises(ConfigErrors, match=r"f.yaml:2: kind: must be one of 'formation'"):
        load_as(path, FormationConfig)


def test_main_exit_codes_and_messages(capsys: pytest.CaptureFixture[str]) -> None:
    assert main([str(HERE / "valid")]) == 0
    assert "5 config files valid" in capsys.readouterr().out
    assert main([str(HERE / "broken" / "negative-width.yaml"), str(HERE / "nope.yaml")]) == 2
    out = capsys.readouterr().out
    assert "negative-width.yaml:6: dr_in: must be > 0 (got -3)" in out
    assert "nope.yaml: file not found" in out
    assert "2 errors in 2 files" in out


def test_main_refuses_an_empty_directory(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert main([str(tmp_path)]) == 2
    assert "directory holds no *.yaml files" in capsys.readouterr().out


def test_main_needs_a_path() -> None:
    with pytest.raises(SystemExit) as info:
        main([])
    assert info.value.code == 2


FIELDS = ("r_star", "gamma", "kappa", "dr_in", "dr_out", "dr_avoid", "eps")
BAD_VALUES = st.sampled_from(["-1", "0", "abc", "true", "[1, 2]", "{a: 1}", ".nan", "null"])


@settings(max_examples=150, deadline=None)
@given(
    order=st.permutations(FIELDS),
    blanks=st.lists(st.integers(0, 2), min_size=len(FIELDS), max_size=len(FIELDS)),
    broken=st.sets(st.sampled_from(FIELDS), min_size=1),
    value=BAD_VALUES,
    data=st.data(),
)
def test_errors_point_at_the_line_of_the_field(order, blanks, broken, value, data) -> None:
    """Whatever the key order and spacing, each bad value is reported at its own line."""
    lines = ["kind: formation"]
    where = {}
    for name, gap in zip(order, blanks, strict=True):
        lines.extend(["# spacer"] * gap)
        if name in broken and data.draw(st.booleans(), label=f"drop {name}"):
            continue
        text = value if name in broken else {"eps": "1.0e-4", "kappa": "1.0"}.get(name, "3")
        lines.append(f"{name}: {text}")
        where[name] = len(lines)
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "formation.yaml"
        path.write_text("\n".join(lines) + "\n")
        with pytest.raises(ConfigErrors) as info:
            load_config(path)
    found = {e.field: e.line for e in info.value.errors}
    assert set(found) == set(broken)
    for name in broken:
        assert found[name] == where.get(name, 1)


def test_merge_keys_may_be_overridden_but_not_repeated(tmp_path: Path) -> None:
    path = tmp_path / "merge.yaml"
    path.write_text(
        "defaults: &table1 {r_star: 7, gamma: 0.5, kappa: 1.0, dr_in: 3, dr_out: 4, dr_avoid: 5,"
        " eps: 1.0e-4}\n"
        "formation:\n"
        "  <<: *table1\n"
        "  gamma: 0.6\n"
    )
    document = load_document(path)
    assert document.problems == ()
    assert FormationConfig.model_validate(document.data["formation"]).gamma == 0.6
    path.write_text(path.read_text() + "  gamma: 0.7\n")
    (problem,) = load_document(path).problems
    assert (problem.line, problem.field) == (5, "formation.gamma")


def test_alias_expansion_is_bounded(tmp_path: Path) -> None:
    lines = ["kind: formation", "l0: &l0 [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]"]
    lines += [f"l{i}: &l{i} [{', '.join([f'*l{i - 1}'] * 10)}]" for i in range(1, 8)]
    path = tmp_path / "bomb.yaml"
    path.write_text("\n".join(lines) + "\n")
    with pytest.raises(ConfigErrors, match="too many values"):
        load_document(path)
