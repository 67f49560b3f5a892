"""FormationParams: validation, Table 1 and derived slopes (docs/equations.md eqs 11-13, 16)."""

from __future__ import annotations

import dataclasses
import math

import pytest
from hypothesis import given
from hypothesis import strategies as st

from companion.formation import FormationParams, avoid_slope

TABLE1 = {
    "r_star": 7.0,
    "gamma": 0.5,
    "kappa": 1.0,
    "dr_in": 3.0,
    "dr_out": 4.0,
    "dr_avoid": 5.0,
    "eps": 1e-4,
}


def test_table1_values_and_derived_alphas():
    p = FormationParams.table1()
    assert dataclasses.asdict(p) == TABLE1
    assert round(p.alpha_in, 4) == 3.0701
    assert round(p.alpha_out, 4) == 2.3026
    assert round(p.alpha_perp, 4) == 0.7519
    assert round(p.alpha_avoid, 4) == 1.8420
    assert p.semi_axes == (7.0, 14.0)


def test_derived_alphas_follow_the_formulas():
    p = FormationParams(r_star=10, gamma=2, kappa=3, dr_in=1, dr_out=2, dr_avoid=4, eps=0.01)
    big_l = math.log(0.99 / 0.01)
    assert p.alpha_in == pytest.approx(big_l / 1)
    assert p.alpha_out == pytest.approx(big_l / 2)
    assert p.alpha_perp == pytest.approx(math.log(100) / 1.5**2)
    assert p.alpha_avoid == pytest.approx(math.log(2.99 / 0.01) / 4)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("r_star", 0.0),
        ("r_star", -7.0),
        ("r_star", math.inf),
        ("gamma", 0.0),
        ("gamma", -0.5),
        ("gamma", math.nan),
        ("kappa", math.inf),
        ("kappa", 1e-5),  # below eps
        ("kappa", 1e-4),  # equal to eps
        ("dr_in", 0.0),
        ("dr_in", -1.0),
        ("dr_out", 0.0),
        ("dr_out", math.nan),
        ("dr_avoid", 0.0),
        ("dr_avoid", -math.inf),
        ("eps", 0.0),
        ("eps", 0.5),
        ("eps", -1e-4),
        ("eps", math.nan),
        ("r_star", "7"),
        ("gamma", None),
        ("kappa", True),
    ],
)
def test_validation_names_the_field(field, value):
    with pytest.raises(ValueError, match=field):
        FormationParams(**{**TABLE1, field: value})


def test_fields_are_coerced_to_float_and_frozen():
    p = FormationParams(**{**TABLE1, "r_star": 7})
    assert isinstance(p.r_star, float)
    with pytest.raises(dataclasses.FrozenInstanceError):
        p.r_star = 8.0  # type: ignore[misc]


def test_replace_validates():
    p = FormationParams.table1()
    assert p.replace(r_star=9.0).r_star == 9.0
    with pytest.raises(ValueError, match="dr_out"):
        p.replace(dr_out=-1.0)


@given(st.floats(0.1, 500.0), st.floats(0.1, 500.0))
def test_from_axes(a, b):
    p = FormationParams.from_axes(a, b, dr_avoid=2.0)
    assert p.r_star == a
    assert p.r_star / p.gamma == pytest.approx(b, rel=1e-12)
    assert p.dr_avoid == 2.0
    assert p.kappa == TABLE1["kappa"]


def test_from_axes_rejects_bad_input():
    with pytest.raises(ValueError, match="a"):
        FormationParams.from_axes(0.0, 3.0)
    with pytest.raises(ValueError, match="b"):
        FormationParams.from_axes(3.0, -1.0)
    with pytest.raises(ValueError, match="gamma"):
        FormationParams.from_axes(3.0, 1.0, gamma=2.0)


def test_avoid_slope_validation():
    assert avoid_slope(1.0, 5.0, 1e-4) == pytest.approx(FormationParams.table1().alpha_avoid)
    with pytest.raises(ValueError, match="kappa"):
        avoid_slope(1e-5, 5.0, 1e-4)
    with pytest.raises(ValueError, match="dr"):
        avoid_slope(1.0, 0.0, 1e-4)


def test_of_copies_the_seven_fields_from_any_object_and_validates() -> None:
    from types import SimpleNamespace

    p = FormationParams.table1()
    assert FormationParams.of(p) == p
    fields = {k: getattr(p, k) for k in ("r_star", "gamma", "kappa", "dr_in", "dr_out",
                                         "dr_avoid", "eps")}
    assert FormationParams.of(SimpleNamespace(**fields, extra=1)) == p
    with pytest.raises(ValueError, match="dr_in"):
        FormationParams.of(SimpleNamespace(**{**fields, "dr_in": -1.0}))
