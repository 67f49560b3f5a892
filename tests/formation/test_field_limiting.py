"""Limiting functions: the boundary values of docs/equations.md (eqs 7-10, 14), agreement with
the printed formulas, and overflow-free evaluation at extreme inputs."""

from __future__ import annotations

import numpy as np
import pytest
from fieldlib_helpers import formation_params, strict_numerics
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from companion.formation import FormationParams, logistic, n_perp, s_avoid, s_in, s_out, sgn

T1 = FormationParams.table1()


def _boundary_values(p: FormationParams) -> None:
    eps, w = p.eps, 0.5 * (p.dr_in + p.dr_out)
    assert s_in(p.r_star, p) == pytest.approx(1 - eps, abs=1e-12)
    assert s_in(p.r_star - p.dr_in, p) == pytest.approx(0.5, abs=1e-12)
    assert s_out(p.r_star, p) == pytest.approx(1 - eps, abs=1e-12)
    assert s_out(p.r_star + p.dr_out, p) == pytest.approx(0.5, abs=1e-12)
    assert n_perp(p.r_star, p) == 1.0
    assert n_perp(p.r_star + w, p) == pytest.approx(eps, rel=1e-9)
    assert n_perp(p.r_star - w, p) == pytest.approx(eps, rel=1e-9)
    assert s_avoid(0.0, p) == pytest.approx(p.kappa - eps, rel=1e-12)
    assert s_avoid(p.dr_avoid, p) == pytest.approx(p.kappa / 2, rel=1e-12)
    assert s_avoid(2 * p.dr_avoid, p) == pytest.approx(eps, rel=1e-9)
    assert sgn(0.0, p) == 0.0


def test_boundary_values_table1():
    _boundary_values(T1)


@settings(max_examples=1000, deadline=None)
@given(formation_params())
def test_boundary_values_any_params(p):
    _boundary_values(p)


def test_limits_far_inside_and_outside():
    assert s_in(0.0, T1) < 1e-5 and s_in(50.0, T1) == pytest.approx(1.0)
    assert s_out(0.0, T1) == pytest.approx(1.0) and s_out(50.0, T1) < 1e-30
    assert sgn(100.0, T1) == pytest.approx(-1.0) and sgn(-100.0, T1) == pytest.approx(1.0)
    assert s_avoid(100.0, T1) < 1e-30


@settings(max_examples=500, deadline=None)
@given(formation_params())
def test_agree_with_printed_formulas(p):
    """Where the naive transcription does not overflow, it gives the same numbers."""
    r = np.concatenate((np.linspace(-50.0, 200.0, 501), p.r_star + np.linspace(-30, 30, 301)))
    clip = 600.0
    naive_in = 1 - 1 / (1 + np.exp(np.clip(p.alpha_in * (r - (p.r_star - p.dr_in)), -clip, clip)))
    naive_out = 1 - 1 / (
        1 + np.exp(np.clip(-p.alpha_out * (r - (p.r_star + p.dr_out)), -clip, clip))
    )
    naive_sgn = 1 - 2.0 / (1 + np.exp(np.clip(-p.alpha_perp * r, -clip, clip)))
    d = np.abs(r)
    naive_avoid = p.kappa / (1 + np.exp(np.clip(p.alpha_avoid * (d - p.dr_avoid), -clip, clip)))
    assert_allclose(s_in(r, p), naive_in, rtol=0, atol=1e-12)
    assert_allclose(s_out(r, p), naive_out, rtol=0, atol=1e-12)
    assert_allclose(n_perp(r, p), np.exp(-p.alpha_perp * (r - p.r_star) ** 2), rtol=0, atol=1e-12)
    assert_allclose(sgn(r, p), naive_sgn, rtol=0, atol=1e-12)
    assert_allclose(s_avoid(d, p), naive_avoid, rtol=0, atol=1e-12 * p.kappa)


@settings(max_examples=3000, deadline=None)
@given(formation_params(), st.floats(-1e6, 1e6))
def test_sgn_is_odd_and_bounded(p, y):
    assert sgn(-y, p) == -sgn(y, p)
    assert -1.0 <= sgn(y, p) <= 1.0
    assert sgn(y, p) * y <= 0


def test_monotonic():
    r = np.linspace(-20, 60, 4001)
    assert np.all(np.diff(s_in(r, T1)) >= 0)
    assert np.all(np.diff(s_out(r, T1)) <= 0)
    assert np.all(np.diff(s_avoid(np.abs(r[r >= 0]), T1)) <= 0)
    d = s_in(r, T1) - s_out(r, T1)
    assert np.all(np.diff(d) >= 0)
    assert np.all(d[r < T1.r_star - 1e-6] < 0) and np.all(d[r > T1.r_star + 1e-6] > 0)


EXTREMES = np.array(
    [0.0, -0.0, 1e-300, -1e-300, 5e-324, 1.0, -1.0, 1e6, -1e6, 1e300, -1e300, 1.7e308, -1.7e308]
)


@pytest.mark.parametrize("p", [T1, FormationParams(1e-3, 1e3, 1e6, 1e-6, 1e5, 1e-6, 1e-12)])
def test_no_warnings_or_nan_at_extremes(p):
    with strict_numerics():
        outs = [
            logistic(EXTREMES),
            s_in(EXTREMES, p),
            s_out(EXTREMES, p),
            n_perp(EXTREMES, p),
            sgn(EXTREMES, p),
            s_avoid(np.abs(EXTREMES), p),
            s_avoid(np.abs(EXTREMES), p, kappa=1e300, dr=1e-300),
        ]
    for out in outs:
        assert out.shape == EXTREMES.shape
        assert np.all(np.isfinite(out))
        assert np.all(out >= -1.0)


def test_logistic_symmetry_and_precision():
    z = np.linspace(-800, 800, 16001)
    assert np.allclose(logistic(z) + logistic(-z), 1.0, atol=1e-15)
    assert logistic(-40.0) == pytest.approx(np.exp(-40.0), rel=1e-12)


def test_s_avoid_override_validation():
    with pytest.raises(ValueError, match="kappa"):
        s_avoid(1.0, T1, kappa=T1.eps / 2)
    with pytest.raises(ValueError, match="dr"):
        s_avoid(1.0, T1, dr=-1.0)
    assert s_avoid(3.0, T1, kappa=4.0, dr=3.0) == pytest.approx(2.0)
