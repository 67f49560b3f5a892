"""Sugeno engine (paper section 3): rule counts, peaks, multilinear interpolation, symmetry,
monotonicity, batch = single, zero-weight guard."""

from __future__ import annotations

import timeit
import warnings
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.interpolate import RegularGridInterpolator

from companion.config.rule_base import load_rule_bases
from companion.fuzzy import Gaussian, InputVariable, SugenoFIS, Triangular

RULES = Path(__file__).resolve().parents[2] / "configs" / "fuzzy" / "maxi-joker.yaml"
BASES = load_rule_bases(RULES)


def test_rule_counts_and_shapes():
    assert BASES["roll_pitch"].rule_count == 375
    assert BASES["roll_pitch"].shape == (5, 5, 5, 3)
    assert BASES["collective"].rule_count == 75
    assert BASES["collective"].shape == (5, 5, 3)
    assert BASES["yaw"].rule_count == 5
    assert all(f.uniform for f in BASES.values())


@pytest.mark.parametrize("name", ["roll_pitch", "collective", "yaw"])
def test_output_at_every_set_peak_is_its_consequent(name):
    fis = BASES[name]
    grid = np.stack(np.meshgrid(*fis.peaks(), indexing="ij"), axis=-1).reshape(-1, len(fis.inputs))
    y = fis.evaluate(grid)
    np.testing.assert_allclose(y, fis.consequents.ravel(), atol=1e-12)
    np.testing.assert_allclose(fis.evaluate_general(grid), fis.consequents.ravel(), atol=1e-12)
    for x, c in zip(grid[::7], fis.consequents.ravel()[::7], strict=True):
        assert fis.evaluate(x) == pytest.approx(c, abs=1e-12)


def _point(fis: SugenoFIS):
    return st.tuples(*(st.floats(v.lo, v.hi) for v in fis.inputs)).map(np.array)


@pytest.mark.parametrize("name", ["roll_pitch", "collective", "yaw"])
def test_between_peaks_matches_multilinear_interpolation(name):
    fis = BASES[name]
    ref = RegularGridInterpolator(fis.peaks(), fis.consequents, method="linear")

    @settings(max_examples=150, deadline=None)
    @given(_point(fis))
    def check(x):
        assert fis.evaluate(x) == pytest.approx(float(ref(x[None])[0]), abs=1e-9)
        assert fis.evaluate_general(x) == pytest.approx(float(ref(x[None])[0]), abs=1e-9)

    check()


@settings(max_examples=100, deadline=None)
@given(st.lists(st.integers(2, 6), min_size=1, max_size=4), st.integers(0, 2**31 - 1))
def test_random_tables_interpolate_and_fast_path_equals_product_and(sizes, seed):
    rng = np.random.default_rng(seed)
    ins = [InputVariable.uniform(f"x{i}", -rng.uniform(0.1, 5), rng.uniform(0.1, 5), n)
           for i, n in enumerate(sizes)]
    fis = SugenoFIS(ins, rng.normal(size=tuple(sizes)))
    x = np.column_stack([rng.uniform(v.lo, v.hi, 64) for v in ins])
    ref = RegularGridInterpolator(fis.peaks(), fis.consequents)(x)
    np.testing.assert_allclose(fis.evaluate(x), ref, atol=1e-9)
    np.testing.assert_allclose(fis.evaluate_general(x), ref, atol=1e-9)


def test_brute_force_product_and_weighted_average():
    """The general path against a literal loop over all 375 rules."""
    fis = BASES["roll_pitch"]
    rng = np.random.default_rng(3)
    for _ in range(5):
        x = np.array([rng.uniform(v.lo, v.hi) for v in fis.inputs])
        mus = [v.memberships(xi) for v, xi in zip(fis.inputs, x, strict=True)]
        num = den = 0.0
        for idx in np.ndindex(fis.shape):
            w = np.prod([m[i] for m, i in zip(mus, idx, strict=True)])
            num += w * fis.consequents[idx]
            den += w
        assert fis.evaluate(x) == pytest.approx(num / den, abs=1e-12)


@pytest.mark.parametrize("name", ["roll_pitch", "collective", "yaw"])
def test_odd_symmetry(name):
    fis = BASES[name]
    rng = np.random.default_rng(1)
    x = np.column_stack([rng.uniform(v.lo * 1.3, v.hi * 1.3, 500) for v in fis.inputs])
    np.testing.assert_allclose(fis.evaluate(-x), -fis.evaluate(x), atol=1e-12)
    assert fis.evaluate(np.zeros(len(fis.inputs))) == pytest.approx(0.0, abs=1e-15)


@pytest.mark.parametrize("name", ["roll_pitch", "collective", "yaw"])
def test_monotone_in_position_error(name):
    fis = BASES[name]
    rng = np.random.default_rng(2)
    e = np.linspace(fis.inputs[0].lo * 1.2, fis.inputs[0].hi * 1.2, 241)
    for _ in range(40):
        rest = [rng.uniform(v.lo, v.hi) for v in fis.inputs[1:]]
        x = np.column_stack([e] + [np.full_like(e, r) for r in rest])
        y = fis.evaluate(x)
        assert np.all(np.diff(y) >= -1e-12)
    y0 = fis.evaluate(np.column_stack([e] + [np.zeros_like(e)] * (len(fis.inputs) - 1)))
    assert y0[0] < 0 < y0[-1]


def test_batch_equals_single_and_inputs_are_clipped():
    fis = BASES["roll_pitch"]
    rng = np.random.default_rng(4)
    x = rng.uniform(-20, 20, size=(300, 4))
    batch = fis.evaluate(x)
    assert batch.shape == (300,)
    single = np.array([fis.evaluate(row) for row in x])
    np.testing.assert_allclose(batch, single, rtol=0, atol=1e-15)   # summation order only
    lo = np.array([v.lo for v in fis.inputs])
    hi = np.array([v.hi for v in fis.inputs])
    np.testing.assert_array_equal(batch, fis.evaluate(np.clip(x, lo, hi)))
    assert isinstance(fis.evaluate(x[0]), float)
    with pytest.raises(ValueError):
        fis.evaluate(np.zeros(3))


def test_outputs_stay_in_unit_interval():
    rng = np.random.default_rng(5)
    for fis in BASES.values():
        x = np.column_stack([rng.uniform(v.lo * 2, v.hi * 2, 2000) for v in fis.inputs])
        y = fis.evaluate(x)
        assert np.all(np.abs(y) <= 1.0 + 1e-12)


def test_zero_total_weight_guard():
    sets = (Triangular(-1.0, -0.8, -0.6), Triangular(0.6, 0.8, 1.0))
    fis = SugenoFIS([InputVariable("x", -1.0, 1.0, sets)], np.array([-1.0, 1.0]), default=0.25)
    assert not fis.uniform
    assert fis.evaluate(np.array([0.0])) == 0.25
    assert fis.evaluate(np.array([-0.8])) == pytest.approx(-1.0)
    np.testing.assert_allclose(fis.evaluate(np.array([[0.0], [0.8], [-0.7]])), [0.25, 1.0, -1.0])


def test_gaussian_sets():
    sets = tuple(Gaussian(m, 0.5) for m in (-1.0, 0.0, 1.0))
    fis = SugenoFIS([InputVariable("x", -1.0, 1.0, sets)], np.array([-1.0, 0.0, 1.0]))
    y = fis.evaluate(np.linspace(-1, 1, 41)[:, None])
    assert np.all(np.diff(y) > 0)
    np.testing.assert_allclose(y, -y[::-1], atol=1e-12)
    mu = np.array([s(0.3) for s in sets])
    assert fis.evaluate(np.array([0.3])) == pytest.approx(mu @ [-1, 0, 1] / mu.sum())


def test_explicit_uniform_sets_take_the_fast_path():
    v = InputVariable.uniform("x", -2.0, 2.0, 5)
    explicit = InputVariable("x", -2.0, 2.0, tuple(Triangular(s.a, s.b, s.c) for s in v.sets))
    assert explicit.is_uniform_partition
    memberships = v.memberships(np.linspace(-3, 3, 61))
    np.testing.assert_allclose(memberships.sum(axis=1), 1.0)


def test_invalid_tables_are_rejected():
    v = InputVariable.uniform("x", -1, 1, 3)
    with pytest.raises(ValueError, match="shape"):
        SugenoFIS([v], np.zeros(4))
    with pytest.raises(ValueError, match="finite"):
        SugenoFIS([v], np.array([0.0, np.nan, 1.0]))
    with pytest.raises(ValueError):
        InputVariable.uniform("x", 1, -1, 3)


def test_one_375_rule_evaluation_is_fast():
    fis = BASES["roll_pitch"]
    x = np.array([1.0, -0.5, 0.05, 0.3])
    runs = np.array(timeit.repeat(lambda: fis.evaluate(x), number=200, repeat=15)) / 200
    assert np.median(runs) < 200e-6   # target ~15-30 us; generous bound for loaded CI machines


def _on_peaks_and_beyond(fis: SugenoFIS, rng: np.random.Generator, n: int) -> np.ndarray:
    """Random inputs over 1.5 times each range, with coordinates snapped onto set peaks, onto
    the range ends and far outside it."""
    lo = np.array([v.lo for v in fis.inputs])
    hi = np.array([v.hi for v in fis.inputs])
    mid, half = (lo + hi) / 2, (hi - lo) / 2
    x = mid + rng.uniform(-1.5, 1.5, (n, len(lo))) * half
    for j, v in enumerate(fis.inputs):
        snap = rng.random(n) < 0.3
        x[snap, j] = rng.choice(np.concatenate([v.peaks, [v.lo, v.hi, v.lo - 1e3, v.hi + 1e3]]),
                                snap.sum())
    grid = np.stack(np.meshgrid(*fis.peaks(), indexing="ij"), axis=-1).reshape(-1, len(lo))
    return np.vstack([x, grid])


@pytest.mark.parametrize("name", ["roll_pitch", "collective", "yaw"])
def test_one_evaluation_path_equals_the_general_and_batch_paths(name):
    fis = BASES[name]
    x = _on_peaks_and_beyond(fis, np.random.default_rng(11), 3000)
    one = np.array([fis.evaluate_one(row) for row in x.tolist()])
    np.testing.assert_allclose(one, fis.evaluate_general(x), rtol=0, atol=1e-12)
    np.testing.assert_allclose(one, fis.evaluate(x), rtol=0, atol=1e-12)
    assert [fis.evaluate(row) for row in x[:50]] == one[:50].tolist()
    grid = x[-fis.rule_count:]
    assert [fis.evaluate_one(row) for row in grid.tolist()] == fis.consequents.ravel().tolist()


@settings(max_examples=60, deadline=None)
@given(st.lists(st.integers(2, 6), min_size=1, max_size=5), st.integers(0, 2**31 - 1))
def test_one_evaluation_on_random_partitions(sizes, seed):
    """Uneven peak spacing (explicit triangles, feet on the neighbouring peaks) and ranges wider
    or narrower than the peaks: still the product-AND weighted average of the general path (one
    to five inputs: the written-out interpolations of 1, 3 and 4 inputs and the loop)."""
    rng = np.random.default_rng(seed)
    ins = []
    for i, n in enumerate(sizes):
        peaks = np.sort(rng.uniform(-5, 5, n)) + np.arange(n) * 1e-3
        sets = tuple(Triangular(-np.inf if k == 0 else peaks[k - 1], peaks[k],
                                np.inf if k == n - 1 else peaks[k + 1]) for k in range(n))
        lo, hi = np.sort(rng.uniform(-6, 6, 2)) + (0.0, 1e-3)
        ins.append(InputVariable(f"x{i}", float(lo), float(hi), sets))
    fis = SugenoFIS(ins, rng.normal(size=tuple(sizes)))
    assert all(v.is_triangular_partition for v in fis.inputs)
    x = _on_peaks_and_beyond(fis, rng, 200)
    one = np.array([fis.evaluate_one(row) for row in x.tolist()])
    np.testing.assert_allclose(one, fis.evaluate_general(x), rtol=0, atol=1e-12)


def test_one_evaluation_guards():
    fis = BASES["collective"]
    assert fis.evaluate_one((np.float64(0.5), 1, -0.25)) == pytest.approx(
        fis.evaluate_general(np.array([0.5, 1.0, -0.25])), abs=1e-12)
    assert fis.evaluate_one([np.nan, 0.0, 0.0]) == fis.default
    with pytest.raises(ValueError, match="3 inputs"):
        fis.evaluate_one([0.0, 0.0])
    gaps = SugenoFIS([InputVariable("x", -1.0, 1.0, (Triangular(-1.0, -0.8, -0.6),
                                                    Triangular(0.6, 0.8, 1.0)))],
                     np.array([-1.0, 1.0]), default=0.25)
    assert not gaps.inputs[0].is_triangular_partition
    assert gaps.evaluate_one([0.0]) == 0.25 and gaps.evaluate_one([0.7]) == pytest.approx(1.0)
    gauss = InputVariable("x", -1.0, 1.0, tuple(Gaussian(m, 0.5) for m in (-1.0, 0.0, 1.0)))
    assert not gauss.is_triangular_partition
    assert InputVariable.uniform("x", -1.0, 1.0, 4).is_triangular_partition


def test_batch_with_nan_rows_gives_default_there_as_the_general_path():
    fis = BASES["collective"]
    x = np.array([[0.5, 1.0, -0.25], [np.nan, 0.0, 0.0], [0.1, np.nan, 0.2], [0.0, 0.0, 0.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = fis.evaluate(x)
    np.testing.assert_allclose(got, fis.evaluate_general(x), rtol=0, atol=1e-12)
    assert got[1] == got[2] == fis.default
    assert np.all(fis.evaluate(np.full((2, 3), np.nan)) == fis.default)
