"""Vehicle parameter files: the shipped configs load; errors name file, field and line."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import pytest

from companion.config import ConfigError
from sitl.model_params import (
    HeliParams,
    ModelParamsError,
    RoverParams,
    load_vehicle,
    parse_vehicle,
)

ROOT = Path(__file__).resolve().parents[2]


@pytest.mark.parametrize(("name", "model", "cls"), [("emaxx.yaml", "rover", RoverParams),
                                                    ("maxi-joker.yaml", "heli", HeliParams)])
def test_shipped_configs_load(name: str, model: str, cls: type) -> None:
    cfg = load_vehicle(ROOT / "configs/vehicles" / name)
    assert cfg.model == model
    assert isinstance(cfg.params, cls)
    assert cfg.source.endswith(name)
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.params.mass_kg = 1.0  # type: ignore[misc]


def test_defaults_fill_omitted_fields() -> None:
    cfg = parse_vehicle("kind: vehicle_model\nmodel: rover\n")
    assert cfg.params == RoverParams()


@pytest.mark.parametrize(
    ("text", "field", "line", "words"),
    [
        ("kind: vehicle_model\nmodel: rover\nparams:\n  wheelbase_m: -1\n",
         "params.wheelbase_m", 4, "> 0"),
        ("kind: vehicle_model\nmodel: rover\nparams:\n  wheelbase: 0.3\n",
         "params.wheelbase", 4, "unknown key"),
        ("kind: vehicle_model\nmodel: rover\nparams:\n  reverse_requires_neutral: 1\n",
         "params.reverse_requires_neutral", 4, "true or false"),
        ("kind: vehicle_model\nmodel: boat\n", "model", 2, "must be one of"),
        ("kind: fleet\nmodel: rover\n", "kind", 1, "vehicle_model"),
        ("kind: vehicle_model\nmodel: heli\nparams:\n  wind:\n    gust_std_mps: [1, 2]\n",
         "params.wind.gust_std_mps", 5, "3 numbers"),
        ("kind: vehicle_model\nmodel: heli\nparams:\n  mass_kg: heavy\n",
         "params.mass_kg", 4, "number"),
        ("kind: vehicle_model\nmodel: rover\nsensors:\n  gps:\n    rate_hz: 0\n",
         "sensors.gps.rate_hz", 5, "> 0"),
        ("kind: vehicle_model\nmodel: rover\nparams:\n  steering_channel: 3\n",
         "params.throttle_channel", 3, "differ"),
    ],
)
def test_errors_name_file_field_and_line(text: str, field: str, line: int, words: str) -> None:
    with pytest.raises(ModelParamsError) as info:
        parse_vehicle(text, "configs/vehicles/x.yaml")
    err = info.value
    assert isinstance(err, ConfigError)
    assert str(err.file) == "configs/vehicles/x.yaml"
    assert err.field == field
    assert err.line == line
    assert words in err.message
    assert str(err).startswith(f"configs/vehicles/x.yaml:{line}: {field}:")


def test_invalid_yaml_and_missing_file(tmp_path: Path) -> None:
    with pytest.raises(ModelParamsError, match="YAML syntax error"):
        parse_vehicle("kind: [vehicle_model\n", "bad.yaml")
    with pytest.raises(ModelParamsError, match="file not found") as info:
        load_vehicle(tmp_path / "missing.yaml")
    assert info.value.file.name == "missing.yaml"
    assert info.value.line is None


def test_direct_construction_is_validated() -> None:
    with pytest.raises(ValueError, match="speed_tau_s"):
        RoverParams(speed_tau_s=0.0)
    with pytest.raises(ValueError, match="servo_azimuth_deg"):
        HeliParams(servo_azimuth_deg=(0.0, 10.0, 240.0))
