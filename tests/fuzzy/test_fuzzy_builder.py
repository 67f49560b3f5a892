"""The rule-base builder and loader (paper section 3 reasoning -> configs/fuzzy YAML)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml

from companion.config.rule_base import (
    RuleBaseError,
    dump_rule_bases,
    load_rule_base,
    load_rule_bases,
    parse_rule_bases,
)
from companion.fuzzy.builder import (
    AIRFRAMES,
    apply_overrides,
    build_controllers,
    build_text,
    collective_rule,
    main,
    roll_pitch_rule,
)

RULES = Path(__file__).resolve().parents[2] / "configs" / "fuzzy" / "maxi-joker.yaml"


def test_committed_yaml_is_the_builder_output():
    text = build_text("maxi-joker", "configs/fuzzy/maxi-joker.yaml")
    assert RULES.read_text() == text
    assert text.startswith("# Fuzzy rule bases for maxi-joker")
    assert "companion fuzzy build --airframe maxi-joker --out configs/fuzzy/maxi-joker.yaml" in text
    assert yaml.safe_load(text)["kind"] == "rule_base"


def test_main_writes_a_loadable_file(tmp_path):
    out = tmp_path / "sub" / "heli.yaml"
    assert main(["build", "--airframe", "maxi-joker", "--out", str(out),
                 "--set", "yaw.k_heading_per_s=2.0"]) == 0
    bases = load_rule_bases(out)
    assert {k: v.rule_count for k, v in bases.items()} == {"roll_pitch": 375, "collective": 75,
                                                           "yaw": 5}
    assert "--set yaw.k_heading_per_s=2.0" in out.read_text()
    assert "k_heading_per_s=2" in out.read_text()
    with pytest.raises(SystemExit):
        main(["build", "--airframe", "maxi-joker", "--out", str(out), "--set", "yaw.nope=1"])


def test_consequents_follow_the_cascade():
    g = AIRFRAMES["maxi-joker"]
    bases = build_controllers(g)
    rp = bases["roll_pitch"]
    rule = roll_pitch_rule(g.roll_pitch)
    e, v, th, a = (p[1] for p in rp.peaks())
    assert rp.consequents[1, 1, 1, 1] == pytest.approx(rule(e, v, th, a))
    # Target to the +side, at rest, level: tilt toward it.
    assert rp.consequents[4, 2, 2, 1] > 0
    # Already tilted beyond the desired angle: rate back.
    assert rp.consequents[2, 2, 4, 1] < 0
    # Acceleration reduces the desired rate.
    assert rp.consequents[2, 2, 2, 2] < rp.consequents[2, 2, 2, 1] < rp.consequents[2, 2, 2, 0]
    co = bases["collective"]
    crule = collective_rule(g.collective)
    assert co.consequents[4, 2, 1] == pytest.approx(crule(g.collective.position_range_m, 0, 0))
    assert co.consequents[4, 2, 1] > 0 > co.consequents[2, 4, 1]
    for fis in bases.values():
        assert np.all(np.abs(fis.consequents) <= 1.0)


def test_overrides():
    g = apply_overrides(AIRFRAMES["maxi-joker"], ["collective.k_accel_per_mps2=0.3"])
    assert g.collective.k_accel_per_mps2 == 0.3
    for bad in ["nope", "foo.bar=1", "yaw.missing=2"]:
        with pytest.raises(ValueError):
            apply_overrides(g, [bad])


def test_loader_round_trip_with_explicit_sets(tmp_path):
    doc = {
        "kind": "rule_base",
        "controllers": {"one": {
            "inputs": [{"name": "x", "range": [-1, 1], "sets": [
                {"shape": "triangular", "points": [None, -1, 0]},
                {"shape": "gaussian", "mean": 0.0, "sigma": 0.4},
                {"shape": "triangular", "points": [0, 1, None]},
            ]}],
            "consequents": [-1, 0, 1],
        }},
    }
    path = tmp_path / "one.yaml"
    path.write_text(yaml.safe_dump(doc))
    fis = load_rule_base(path)
    assert math.isinf(fis.inputs[0].sets[0].a)
    again = parse_rule_bases(yaml.safe_load(dump_rule_bases({"one": fis})))["one"]
    x = np.linspace(-1, 1, 11)[:, None]
    np.testing.assert_allclose(again.evaluate(x), fis.evaluate(x))


@pytest.mark.parametrize("mutate, field", [
    (lambda d: d.update(kind="vehicle"), "kind"),
    (lambda d: d.update(controllers={}), "controllers"),
    (lambda d: d["controllers"]["yaw"].update(consequents=[1, 2]), "controllers.yaw.consequents"),
    (lambda d: d["controllers"]["yaw"]["inputs"][0].update(range=[1]),
     "controllers.yaw.inputs[0].range"),
    (lambda d: d["controllers"]["yaw"]["inputs"][0].update(sets="five"),
     "controllers.yaw.inputs[0].sets"),
])
def test_loader_errors_name_the_field(mutate, field):
    doc = yaml.safe_load(RULES.read_text())
    mutate(doc)
    with pytest.raises(RuleBaseError) as err:
        parse_rule_bases(doc, "x.yaml")
    assert err.value.field == field
    assert str(err.value.file) == "x.yaml"


def test_load_rule_base_selects_a_controller():
    assert load_rule_base(RULES, "yaw").rule_count == 5
    with pytest.raises(RuleBaseError):
        load_rule_base(RULES)
    with pytest.raises(RuleBaseError):
        load_rule_base(RULES, "tail")
