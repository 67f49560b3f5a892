"""The many-robot paths (issue 19): the cell list of eqs 13-16 against a dense reference, and the
chunked formation field (eqs 2-12) against the step-by-step functions, on random swarms and
edge cases (coincident robots, pairs at exactly the cutoff, robots without neighbours, n = 0
and n = 1, far and far-flung points)."""

from __future__ import annotations

import numpy as np
import pytest
from fieldlib_helpers import dense_hypot_avoidance, random_points, reference_formation, seeds
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.formation import (
    FormationParams,
    avoidance_vector,
    batch,
    cells,
    field_vector,
    formation_vector,
)
from companion.formation import avoidance as avoidance_module

T1 = FormationParams.table1()
CUT = 2 * T1.dr_avoid
MODES = ("rear", "front", "cw", "ccw", "none")


def _close(got, ref):
    """Within 1e-12 of the reference (relative to the largest component once it exceeds 1)."""
    assert got.shape == ref.shape
    assert np.all(np.isfinite(got))
    tol = 1e-12 * max(1.0, float(np.abs(ref).max(initial=0.0)))
    assert float(np.abs(got - ref).max(initial=0.0)) <= tol


def _swarm(kind: str, n: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    side = np.sqrt(max(n, 1) * 36.0)  # the benchmark's density: ~9 neighbours within 10 m
    if kind == "uniform":
        return rng.uniform(-side / 2, side / 2, (n, 2))
    if kind == "coincident":  # clusters of exactly coincident robots
        spots = rng.uniform(-side / 2, side / 2, (max(n // 8, 1), 2))
        return spots[rng.integers(spots.shape[0], size=n)]
    if kind == "lattice":  # every neighbour at exactly the cutoff (or sqrt 2 of it)
        k = int(np.ceil(np.sqrt(n)))
        grid = np.stack(np.meshgrid(np.arange(k), np.arange(k)), -1).reshape(-1, 2)[:n]
        return grid * CUT + 1e4
    if kind == "just_inside":  # neighbours one unit in the last place inside the cutoff
        k = int(np.ceil(np.sqrt(n)))
        grid = np.stack(np.meshgrid(np.arange(k), np.arange(k)), -1).reshape(-1, 2)[:n]
        return grid * np.nextafter(CUT, 0.0)
    if kind == "isolated":  # nobody within the cutoff
        return rng.permutation(n)[:, None] * np.array([3.0 * CUT, 0.0]) + [0.0, 7.0]
    if kind == "far":  # far from the origin, on cell edges
        return rng.integers(-40, 40, (n, 2)) * CUT + 1e9 + rng.uniform(0, 1, (n, 2)) * 3
    if kind == "sparse":  # a box of many more cells than points: the binary-search path
        pts = rng.uniform(-1e6, 1e6, (n, 2))
        pts[: n // 2] = pts[0] + rng.uniform(-CUT, CUT, (n // 2, 2))
        return pts
    raise ValueError(kind)


KINDS = ("uniform", "coincident", "lattice", "just_inside", "isolated", "far", "sparse")


@pytest.mark.parametrize("kind", KINDS)
@pytest.mark.parametrize("n", [65, 700, 5000])
def test_swarm_avoiding_itself_equals_dense(kind, n):
    pts = _swarm(kind, n, seed=n)
    assert n * n > avoidance_module.DENSE_MAX_PAIRS  # the cell list runs
    got = avoidance_vector(pts, pts, T1)
    _close(got, dense_hypot_avoidance(pts, pts, T1.kappa, T1.dr_avoid, T1.eps))
    _close(avoidance_vector(pts, pts.copy(), T1), got)  # equal values, other memory


@pytest.mark.parametrize("kind", KINDS)
def test_points_avoiding_others_equal_dense(kind):
    oth = _swarm(kind, 900, seed=3)
    pts = np.concatenate((oth[:300] + 0.5, oth[300:400], _swarm(kind, 50, seed=4)))
    got = avoidance_vector(pts, oth, T1)
    _close(got, dense_hypot_avoidance(pts, oth, T1.kappa, T1.dr_avoid, T1.eps))


def test_pairs_at_exactly_the_cutoff_are_dropped_inside_kept():
    """Pairs at 10 m exactly (on an axis, and 6-8-10) add nothing; one ulp closer they do."""
    base = _swarm("uniform", 3000, seed=9) + 1e5  # far away: the pairs below stand alone
    exact = np.array([[0.0, 0.0], [CUT, 0.0], [0.0, 50.0], [6.0, 58.0]])
    inside = np.array([[0.0, 100.0], [np.nextafter(CUT, 0.0), 100.0]])
    pts = np.concatenate((exact, inside, base))
    got = avoidance_vector(pts, pts, T1)
    assert np.all(got[:4] == 0.0)
    assert got[4, 0] < 0 < got[5, 0]
    assert got[4, 0] == -got[5, 0]
    _close(got, dense_hypot_avoidance(pts, pts, T1.kappa, T1.dr_avoid, T1.eps))
    small = np.concatenate((exact, inside))  # the dense path decides them alike
    assert np.array_equal(avoidance_vector(small, small, T1)[:4], np.zeros((4, 2)))


def test_robots_without_neighbours_get_exact_zeros():
    pts = _swarm("isolated", 500, seed=1)
    assert np.array_equal(avoidance_vector(pts, pts, T1), np.zeros((500, 2)))


def test_coincident_robots_push_each_other_not_at_all():
    pts = np.repeat(np.array([[1.0, 2.0], [30.0, 2.0]]), 200, axis=0)
    assert np.array_equal(avoidance_vector(pts, pts, T1), np.zeros((400, 2)))


@pytest.mark.parametrize("n", [0, 1])
def test_no_robots_and_one_robot(n):
    pts = _swarm("uniform", n, seed=0)
    assert avoidance_vector(pts, pts, T1).shape == (n, 2)
    assert np.array_equal(avoidance_vector(pts, pts, T1), np.zeros((n, 2)))
    got = field_vector(pts, [1.0, -2.0], 0.4, T1, pts)
    assert got.shape == (n, 2)
    assert np.array_equal(got, reference_formation(pts, [1.0, -2.0], 0.4, T1))
    assert avoidance_vector(pts, _swarm("uniform", 5000, seed=1), T1).shape == (n, 2)


def test_a_lone_query_with_more_candidates_than_a_block():
    """A point among more coincident others than a block holds gets its own arrays."""
    oth = np.zeros((avoidance_module.PAIR_BLOCK + 10, 2))
    oth[::2] = [3.0, 4.0]
    got = avoidance_vector(np.array([[0.0, 0.0], [1.0, 1.0]]), oth, T1)
    ref = dense_hypot_avoidance([[0.0, 0.0], [1.0, 1.0]], oth, T1.kappa, T1.dr_avoid, T1.eps)
    _close(got, ref)


@settings(max_examples=40, deadline=None)
@given(seeds, st.integers(65, 2500), st.floats(0.05, 4.0), st.floats(0.3, 20.0),
       st.floats(0.2, 5.0), st.booleans())
def test_random_swarms_and_tunings_equal_dense(seed, n, density, dr, kappa, cross):
    rng = np.random.default_rng(seed)
    side = np.sqrt(n / density) * dr
    pts = rng.uniform(-side, side, (n, 2)) + rng.uniform(-1e4, 1e4, 2)
    pts[: n // 10] = pts[n // 10: 2 * (n // 10)]  # some coincident pairs
    oth = pts if not cross else np.concatenate((pts[::3], rng.uniform(-side, side, (n // 2, 2))))
    got = avoidance_vector(pts, oth, T1, kappa=kappa, dr=dr)
    _close(got, dense_hypot_avoidance(pts, oth, kappa, dr, T1.eps))


def test_cell_list_rows_cover_the_cutoff():
    """The half-heights of the side windows bound every pair within the cutoff (eq 16's c)."""
    assert cells.HALF_ROWS[0] == cells.ROWS
    for k in range(1, cells.STRIPS + 1):
        dx = (k - 1) / cells.STRIPS
        assert cells.HALF_ROWS[k] >= cells.ROWS * np.sqrt(1.0 - dx * dx)


# -- the formation field (eqs 2-12): bit-identical to the step-by-step functions --------------


@pytest.mark.parametrize("n", [0, 1, 2, 37, batch.CHUNK - 1, batch.CHUNK, batch.CHUNK + 1,
                               3 * batch.CHUNK + 5])
@pytest.mark.parametrize("mode", MODES)
def test_formation_vector_is_bit_identical_to_the_functions(n, mode):
    rng = np.random.default_rng(n)
    pts = random_points(n, n, scale=300.0)
    pts[: n // 5] = [2.0, -1.0]  # at the centre exactly: G+ = (-1, 0) there
    for center, heading in (([2.0, -1.0], 0.3), (rng.normal(size=(n, 2)), rng.normal(size=n))):
        for centering, margin in ((0.0, 0.0), (0.6, 0.4)):
            got = formation_vector(pts, center, heading, T1, mode, centering, margin)
            ref = reference_formation(pts, center, heading, T1, mode, centering, margin)
            assert np.array_equal(got, ref)
            assert np.array_equal(np.signbit(got), np.signbit(ref))


@settings(max_examples=60, deadline=None)
@given(seeds, st.sampled_from(MODES), st.floats(0.2, 5.0), st.floats(1.0, 60.0))
def test_formation_vector_bit_identical_for_any_tuning(seed, mode, gamma, r_star):
    p = FormationParams(r_star=r_star, gamma=gamma, kappa=1.0, dr_in=r_star / 3,
                        dr_out=r_star / 2, dr_avoid=5.0, eps=1e-4)
    pts = random_points(seed, 2 * batch.CHUNK + 3, scale=10 * r_star)
    got = formation_vector(pts, [0.5, 0.25], -1.2, p, mode)
    assert np.array_equal(got, reference_formation(pts, [0.5, 0.25], -1.2, p, mode))


def test_single_point_and_broadcast_centres_keep_their_shapes():
    one = formation_vector([3.0, 4.0], [0.0, 0.0], 0.0, T1)
    assert one.shape == (2,)
    assert np.array_equal(one, reference_formation([[3.0, 4.0]], [0.0, 0.0], 0.0, T1)[0])
    centres = np.random.default_rng(2).normal(size=(5, 2))
    many = formation_vector([[3.0, 4.0]], centres, np.zeros(5), T1)  # one point, five centres
    assert np.array_equal(many, reference_formation([[3.0, 4.0]], centres, np.zeros(5), T1))


@pytest.mark.parametrize("n", [1000, 20000])
def test_field_vector_of_a_swarm_equals_its_parts(n):
    pts = _swarm("uniform", n, seed=n)
    got = field_vector(pts, np.zeros(2), 0.3, T1, pts)
    ref = reference_formation(pts, np.zeros(2), 0.3, T1) + (
        dense_hypot_avoidance(pts, pts, T1.kappa, T1.dr_avoid, T1.eps) if n <= 1000 else
        avoidance_vector(pts, pts, T1))
    _close(got, ref)
