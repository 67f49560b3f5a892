"""Avoidance (docs/equations.md eqs 13-16): pair symmetry, monotonicity, the cutoff, and the grid
hash against a dense all-pairs reference."""

from __future__ import annotations

import time

import numpy as np
import pytest
from fieldlib_helpers import dense_avoidance, formation_params, seeds, strict_numerics
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from companion.formation import FormationParams, avoidance_vector, neighbor_pairs, s_avoid
from companion.formation.avoidance import DENSE_MAX_PAIRS, _candidate_pairs

T1 = FormationParams.table1()


@settings(max_examples=2000, deadline=None)
@given(
    formation_params(),
    st.tuples(st.floats(-1e3, 1e3), st.floats(-1e3, 1e3)),
    st.floats(1e-3, 1.99),
    st.floats(-np.pi, np.pi),
)
def test_two_points_equal_and_opposite(p, a, frac, ang):
    a = np.array(a)
    d = frac * p.dr_avoid
    b = a + d * np.array([np.cos(ang), np.sin(ang)])
    v = avoidance_vector(np.array([a, b]), np.array([a, b]), p)
    assert_allclose(v[0], -v[1], rtol=0, atol=1e-9 * p.kappa * p.dr_avoid)
    # pointing away from the other point, with magnitude S_avoid(d) * d (eq 15)
    assert v[0] @ (a - b) > 0
    assert np.hypot(*v[0]) == pytest.approx(s_avoid(d, p) * d, rel=1e-6)


def test_decreasing_with_distance():
    """The weight S_avoid falls with distance everywhere; the push |v| = S_avoid(d) d falls from
    dR_avoid outward (for ln((kappa - eps)/eps) > 2, as in Table 1)."""
    d = np.linspace(0.0, 3 * T1.dr_avoid, 3001)
    w = s_avoid(d, T1)
    assert np.all(np.diff(w) < 0)
    push = np.hypot(*np.array([avoidance_vector([x, 0.0], [[0.0, 0.0]], T1) for x in d]).T)
    beyond = d >= T1.dr_avoid
    inside_cut = d < 2 * T1.dr_avoid
    assert np.all(np.diff(push[beyond & inside_cut]) < 0)
    assert np.all(push[d >= 2 * T1.dr_avoid] == 0.0)


def test_the_point_itself_adds_nothing():
    p = np.array([[3.0, 4.0]])
    assert np.all(avoidance_vector(p, p, T1) == 0.0)
    pts = np.array([[0.0, 0.0], [1.0, 0.0]])
    assert_allclose(avoidance_vector(pts, pts, T1), avoidance_vector(pts, pts[::-1], T1))


def test_cutoff_bound_on_dropped_contributions():
    d = np.linspace(2 * T1.dr_avoid, 100.0, 1000)
    assert np.all(s_avoid(d, T1) * d < 2 * T1.eps * T1.dr_avoid * (1 + 1e-9))
    assert np.all(avoidance_vector([[0.0, 0.0]], [[10.0, 0.0], [0.0, 10.5]], T1) == 0.0)


def _clouds(seed: int, n: int, m: int, dr: float) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    kind = seed % 4
    if kind == 0:  # uniform, moderate density
        side = np.sqrt(max(n, m)) * dr
        pts, oth = rng.uniform(-side, side, (n, 2)), rng.uniform(-side, side, (m, 2))
    elif kind == 1:  # clustered, with exact duplicates
        centres = rng.uniform(-50 * dr, 50 * dr, (5, 2))
        pts = centres[rng.integers(5, size=n)] + rng.normal(0, dr, (n, 2))
        oth = np.concatenate((pts[: m // 2], centres[rng.integers(5, size=m - m // 2)]))
    elif kind == 2:  # on cell boundaries (multiples of the cutoff), far from the origin
        grid = rng.integers(-20, 20, (n + m, 2)) * (2 * dr) + 1e9
        pts, oth = grid[:n].astype(float), grid[n:].astype(float)
        pts[: n // 2] += rng.uniform(-dr, dr, (n // 2, 2))
    else:  # points are the others (the swarm case)
        side = np.sqrt(n) * dr * 0.8
        pts = rng.uniform(-side, side, (n, 2))
        oth = pts.copy()
    return pts, oth


@settings(max_examples=60, deadline=None)
@given(seeds, st.integers(70, 400), st.integers(70, 400), st.floats(0.5, 10.0))
def test_grid_equals_dense(seed, n, m, dr):
    pts, oth = _clouds(seed, n, m, dr)
    if pts.shape[0] * oth.shape[0] <= DENSE_MAX_PAIRS:
        return
    got = avoidance_vector(pts, oth, T1, kappa=2.0, dr=dr)
    ref = dense_avoidance(pts, oth, 2.0, dr, T1.eps)
    assert_allclose(got, ref, rtol=0, atol=1e-9 * (1 + np.abs(ref).max()))


def test_dense_path_agrees_with_reference():
    pts, oth = _clouds(3, 50, 50, T1.dr_avoid)
    assert pts.shape[0] * oth.shape[0] <= DENSE_MAX_PAIRS
    ref = dense_avoidance(pts, oth, T1.kappa, T1.dr_avoid, T1.eps)
    assert_allclose(avoidance_vector(pts, oth, T1), ref, rtol=0, atol=1e-12)


@pytest.mark.parametrize("seed", range(4))
def test_neighbor_pairs_equal_brute_force(seed):
    pts, oth = _clouds(seed, 300, 200, 2.0)
    i, j = neighbor_pairs(pts, oth, 4.0)
    d = np.hypot(*(pts[:, None, :] - oth[None, :, :]).transpose(2, 0, 1))
    bi, bj = np.nonzero(d < 4.0)
    assert sorted(zip(i.tolist(), j.tolist(), strict=True)) == sorted(
        zip(bi.tolist(), bj.tolist(), strict=True)
    )


def test_scales_with_neighbours_not_with_n_squared():
    """At constant density the candidate pairs per point stay bounded as N grows (O(N k))."""
    rng = np.random.default_rng(0)
    per_point = []
    for n in (1_000, 4_000, 16_000, 64_000):
        side = np.sqrt(n) * 5.0  # about one robot per 25 m^2
        pts = rng.uniform(0, side, (n, 2))
        i, _ = _candidate_pairs(pts, pts, 10.0)
        per_point.append(i.size / n)
    assert max(per_point) < 1.3 * min(per_point)
    assert max(per_point) < 40
    start = time.perf_counter()
    avoidance_vector(pts, pts, T1)
    assert time.perf_counter() - start < 5.0  # 64k robots; dense would hold 4e9 pairs


def test_no_warnings_or_nan_at_extremes():
    pts = np.array([[0.0, 0.0], [1e-300, 0.0], [5e-324, 5e-324], [1e300, -1e300], [-1e300, 0.0]])
    big = np.concatenate([pts] * 200)
    with strict_numerics():
        outs = [
            avoidance_vector(pts, pts, T1),
            avoidance_vector(big, big, T1),
            avoidance_vector(pts, pts, T1, kappa=1e6, dr=1e-6),
        ]
    for out in outs:
        assert np.all(np.isfinite(out))


def test_override_validation():
    with pytest.raises(ValueError, match="kappa"):
        avoidance_vector([[0.0, 0.0]], [[1.0, 0.0]], T1, kappa=0.0)
    with pytest.raises(ValueError, match="dr"):
        avoidance_vector([[0.0, 0.0]], [[1.0, 0.0]], T1, dr=0.0)
