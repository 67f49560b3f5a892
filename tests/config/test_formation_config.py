"""The formation schema: Table 1 loads, bad values name file, line and field."""

from __future__ import annotations

from pathlib import Path

import pytest

from companion.config import ConfigErrors, FormationConfig, load_as, load_config

ROOT = Path(__file__).resolve().parents[2]
TABLE1 = ROOT / "configs" / "formation" / "table1.yaml"


def test_table1_loads_typed_and_frozen() -> None:
    cfg = load_config(TABLE1)
    assert isinstance(cfg, FormationConfig)
    assert (cfg.r_star, cfg.gamma, cfg.kappa) == (7.0, 0.5, 1.0)
    assert (cfg.dr_in, cfg.dr_out, cfg.dr_avoid, cfg.eps) == (3.0, 4.0, 5.0, 1e-4)
    assert cfg.tangential == "rear"
    with pytest.raises(ValueError):
        cfg.r_star = 8.0  # type: ignore[misc]


def test_load_as_accepts_yaml12_float_without_dot(tmp_path: Path) -> None:
    path = tmp_path / "f.yaml"
    path.write_text(TABLE1.read_text().replace("1.0e-4", "1e-4"))
    assert load_as(path, FormationConfig).eps == 1e-4


def test_to_params_builds_formation_params() -> None:
    formation = pytest.importorskip("companion.formation")
    if not hasattr(formation, "FormationParams"):
        pytest.skip("companion.formation.FormationParams not exported yet")
    params = load_config(TABLE1).to_params()
    assert isinstance(params, formation.FormationParams)
    assert params.r_star == 7.0 and params.eps == 1e-4


def test_all_errors_of_a_file_are_reported(tmp_path: Path) -> None:
    path = tmp_path / "bad.yaml"
    path.write_text(
        "kind: formation\n"
        "r_star: abc\n"
        "gamma: 0.5\n"
        "kappa: 1.0\n"
        "dr_in: -3\n"
        "dr_outt: 4\n"
        "dr_avoid: 5\n"
        "eps: 1e-4\n"
    )
    with pytest.raises(ConfigErrors) as info:
        load_config(path)
    found = {(e.line, e.field) for e in info.value.errors}
    assert found == {(1, "dr_out"), (2, "r_star"), (5, "dr_in"), (6, "dr_outt")}
    text = str(info.value)
    assert f"{path.name}:5: dr_in: must be > 0 (got -3)" in text
    assert "did you mean 'dr_out'?" in text
