"""What a follower adds to the paper's field (docs/equations.md, "Beyond the paper"): the
centring spring and its way round a blocking neighbour, the avoidance margins from reported
accuracies, and that each is exactly the paper's field when off."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.formation import (
    PAPER,
    BeyondPaper,
    FormationParams,
    approach_stretch,
    field_at,
    field_constants,
    field_vector,
    formation_vector,
    normal_weight,
    pair_margin,
    s_in,
    s_out,
)
from companion.formation.avoidance import avoid_against, avoid_one
from companion.formation.field import band_middle, edge_margin, way_round

T1 = FormationParams.table1()
K1 = field_constants(T1)
R = np.linspace(0.0, 20.0, 401)


def test_centring_off_is_the_paper_exactly():
    pts = np.random.default_rng(1).uniform(-20, 20, (50, 2))
    nb = np.random.default_rng(2).uniform(-20, 20, (6, 2))
    assert np.array_equal(normal_weight(R, T1), s_in(R, T1) - s_out(R, T1))
    assert np.array_equal(formation_vector(pts, (1, 2), 0.3, T1, "rear", 0.0),
                          formation_vector(pts, (1, 2), 0.3, T1, "rear"))
    assert np.array_equal(field_vector(pts, (1, 2), 0.3, T1, nb, centering=0.0),
                          field_vector(pts, (1, 2), 0.3, T1, nb))
    x, y = pts[0]
    others = nb.tolist()
    assert field_at(x, y, 1, 2, 0.3, others, K1, "rear", 0.0, None) == field_at(
        x, y, 1, 2, 0.3, others, K1, "rear")


def test_centring_weight_is_bounded_monotone_and_keeps_off_the_edges():
    mid, scale = band_middle(T1)
    assert (mid, scale) == (7.5, 0.875)
    flat = s_in(R, T1) - s_out(R, T1)
    for margin, m in ((0.0, 1.75), (1.34, 1.75), (2.0, 2.0), (9.0, 2.625)):
        assert edge_margin(T1, margin) == m
        w = normal_weight(R, T1, 1.0, margin)
        assert np.all(np.abs(w) <= 1.0)
        assert np.all(np.diff(w) >= -1e-12)
        # the paper's weight wherever the follower is more than m inside the band
        lo, hi = 4.0 + m, 11.0 - m
        slack = (lo < R) & (hi > R)
        assert np.array_equal(w[slack], flat[slack])
        # within m of an edge: pushed off it, toward the middle, by more than the paper
        near_in, near_out = 4.0 + 0.5 * m, 11.0 - 0.5 * m
        inner = (R >= 4.0) & (near_in > R)
        outer = (R <= 11.0) & (near_out < R)
        assert np.all(w[inner] < flat[inner] - 0.2) and np.all(w[outer] > flat[outer] + 0.2)
    # at an edge with the least margin (2 s): 96 % of the gain on top of the paper's 0.5
    assert normal_weight(np.array([11.0]), T1, 0.3)[0] == pytest.approx(
        0.5 + 0.3 * math.tanh(2.0), abs=1e-3)


def test_centring_array_and_float_paths_agree():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-18, 18, (200, 2))
    nb = rng.uniform(-18, 18, (5, 2))
    for mode in ("rear", "front", "cw", "ccw", "none"):
        batch = field_vector(pts, (0.5, -1.0), 0.7, T1, nb, tangential=mode, centering=0.6)
        one = np.array([field_vector(p, (0.5, -1.0), 0.7, T1, nb, tangential=mode,
                                     centering=0.6) for p in pts])
        np.testing.assert_allclose(batch, one, atol=1e-12)


def test_way_round_only_where_a_neighbour_blocks_the_pull():
    # pulled inward (normal > 0), pushed outward (an < 0): slide; same way: nothing
    assert way_round(0.8, -0.5, 1.0, 1.0) == pytest.approx(0.4)
    assert way_round(0.8, 0.5, 1.0, 1.0) == 0.0
    # front-ward on both halves for one pulled in, rear-ward for one pushed out
    assert way_round(0.8, -0.5, -1.0, 1.0) == pytest.approx(-0.4)
    assert way_round(-0.8, 0.5, 1.0, 1.0) == pytest.approx(-0.4)
    assert way_round(0.8, -0.5, 1.0, 0.0) == 0.0


def test_a_follower_behind_two_that_hold_the_rear_slides_round_them():
    """Right behind (outside) a pair at the rear of the ring, the pair's push and the rear
    mode's pull bring the follower back to the point between them: a trap, once the spring
    holds the pair at the band's middle. The slide turns that point into an unstable one: the
    follower moves off it along y, toward the ring's front on its side."""
    pair = [[-6.7, -4.2], [-6.7, 4.2]]
    for y in (0.5, -0.5):
        without = field_at(-13.0, y, 0.0, 0.0, 0.0, pair, K1, "rear", 0.0)
        slid = field_at(-13.0, y, 0.0, 0.0, 0.0, pair, K1, "rear", 1.0)
        assert math.copysign(1.0, without[1]) == -math.copysign(1.0, y)
        assert math.copysign(1.0, slid[1]) == math.copysign(1.0, y)


def test_zero_margins_are_eq_14_and_margins_widen_the_spacing():
    others = [[3.0, 0.0], [0.0, -6.0], [12.0, 12.0]]
    plain = avoid_one(0.0, 0.0, others, 1.0, K1.alpha_avoid, K1.dr_avoid)
    zero = avoid_one(0.0, 0.0, others, 1.0, K1.alpha_avoid, K1.dr_avoid, [0.0] * 3,
                     K1.avoid_logit)
    np.testing.assert_allclose(zero, plain, rtol=1e-12)
    # S_avoid(dr + m) = kappa / 2: the half-weight point moves out by the margin
    for m in (0.5, 2.0):
        half = avoid_one(0.0, 0.0, [[-(5.0 + m), 0.0]], 1.0, K1.alpha_avoid, 5.0, [m],
                         K1.avoid_logit)
        assert half[0] == pytest.approx(0.5 * (5.0 + m))
    assert field_at(0, 0, 30, 0, 0, [[-5.5, 0.0]], K1, "none", 0.0, [2.0])[0] > field_at(
        0, 0, 30, 0, 0, [[-5.5, 0.0]], K1, "none")[0]
    with pytest.raises(ValueError, match="margins"):
        avoid_one(0.0, 0.0, others, 1.0, K1.alpha_avoid, 5.0, [1.0], K1.avoid_logit)


def test_pair_margin_is_z_sigmas_of_the_difference_of_the_two_errors():
    assert pair_margin(1.0, 1.0, 2.0, 0.0) == pytest.approx(2.0 * math.sqrt(2.0))
    # shared error cancels: two standard receivers of one field
    assert pair_margin(2.12, 2.12, 2.0, 0.95) == pytest.approx(2.0 * 2.12 * math.sqrt(0.1))
    # an RTK receiver shares none of it: the difference is the standard one's whole error
    assert pair_margin(0.014, 2.12, 2.0, 0.95) == pytest.approx(2.0 * 2.12, rel=0.02)
    assert pair_margin(math.nan, 2.0, 2.0, 0.95) == pytest.approx(4.0)
    assert pair_margin(2.0, 2.0, 2.0, 1.0) == 0.0
    assert pair_margin(2.0, 1.0, 0.0, 0.5) == 0.0


def test_beyond_paper_defaults_are_the_paper_and_values_are_checked():
    assert BeyondPaper() == PAPER and PAPER.pure
    assert not BeyondPaper(centering=0.5).pure
    for bad in ({"centering": 1.5}, {"centering": -0.1}, {"accuracy_correlation": 2.0},
                {"accuracy_sigmas": -1.0}, {"heading_rate": 0.0}, {"heading_hold_s": math.nan},
                {"heading_rate": math.inf}):
        with pytest.raises(ValueError, match=next(iter(bad))):
            BeyondPaper(**bad)


def test_approach_stretch_is_one_inside_the_band_and_grows_beyond_it():
    """1 up to the band's outer edge (r = R* + dR_out = 11), then 1 + g (r - 11); g = 0: 1."""
    pts = np.array([[0.0, 0.0], [9.0, 0.0], [11.0, 0.0], [15.0, 0.0], [0.0, 30.0],
                    [-120.0, 0.0]])
    s = approach_stretch(pts, (0.0, 0.0), 0.0, T1, 0.25)
    # (0, 30): r = gamma * 30 = 15 (eq 5), 4 beyond the edge
    assert s == pytest.approx([1.0, 1.0, 1.0, 2.0, 2.0, 1.0 + 0.25 * 109])
    assert np.array_equal(approach_stretch(pts, (0.0, 0.0), 0.0, T1, 0.0), np.ones(6))
    assert approach_stretch((15.0, 0.0), (0.0, 0.0), 0.0, T1, 0.25) == pytest.approx(2.0)
    with pytest.raises(ValueError, match="approach_gain"):
        BeyondPaper(approach_gain=-0.1)


def test_the_tangential_drift_yields_to_the_neighbours_ahead_only():
    """On the left half of Table 1's ring (y_r > 0) the rear mode drifts a follower toward the
    rear (-x). A neighbour further toward the rear pushes against that drift: with the yield
    the drift is scaled by ``1 - y a`` (``a`` that push, avoid_against); one behind it, pushing
    it on, changes nothing; yield 0 is the paper's field exactly."""
    x, y = 7.0 * math.cos(math.radians(150)), 14.0 * math.sin(math.radians(150))
    ahead = [[-7.0, 0.0]]  # the rear point, 7.1 m away
    behind = [[7.0 * math.cos(math.radians(135)), 14.0 * math.sin(math.radians(135))]]
    for others in (ahead, behind):
        assert field_at(x, y, 0, 0, 0, others, K1, "rear", 1.0) == field_at(
            x, y, 0, 0, 0, others, K1, "rear", 1.0, None, 0.0, 0.0)
    alone = np.array(field_at(x, y, 0, 0, 0, [], K1, "rear", 1.0, None, 0.0, 1.0))
    drift = alone - np.array(field_at(x, y, 0, 0, 0, [], K1, "none", 1.0))
    toward = drift / np.hypot(*drift)
    assert toward[0] < 0  # toward the rear
    _, _, push = avoid_against(x, y, ahead, 1.0, K1.alpha_avoid, K1.dr_avoid,
                               toward=tuple(toward))
    assert 0.05 < push < 1.0
    for y_gain in (0.5, 1.0):
        without = np.array(field_at(x, y, 0, 0, 0, ahead, K1, "rear", 1.0, None, 0.0, 0.0))
        yielded = np.array(field_at(x, y, 0, 0, 0, ahead, K1, "rear", 1.0, None, 0.0, y_gain))
        np.testing.assert_allclose(without - yielded, drift * min(1.0, y_gain * push),
                                   atol=1e-12)
    same = field_at(x, y, 0, 0, 0, behind, K1, "rear", 1.0, None, 0.0, 1.0)
    assert same == field_at(x, y, 0, 0, 0, behind, K1, "rear", 1.0, None, 0.0, 0.0)
    assert avoid_against(x, y, behind, 1.0, K1.alpha_avoid, K1.dr_avoid,
                         toward=tuple(toward))[2] == 0.0


def _settle(n: int, seed: int, steps: int = 3000, dt: float = 0.05) -> tuple[float, float]:
    """``n`` followers started at random places in the rear half of Table 1's ring (RTK: no
    margin), each moving at 1.75 times its field (the trucks' speed gain) around a standing
    formation; over the last third of 150 s: how far the nearest is inside the band's nearer
    edge (units of ``r``) and the closest pair (m)."""
    rng = np.random.default_rng(seed)
    ang = np.radians(np.sort(rng.uniform(100.0, 260.0, n)))
    r0 = 7.0 + rng.uniform(-2.5, 3.5, n)
    p = np.stack([r0 * np.cos(ang), 2.0 * r0 * np.sin(ang)], axis=1)
    inside, pair = math.inf, math.inf
    for step in range(steps):
        pts = p.tolist()
        v = np.array([field_at(x, y, 0, 0, 0, pts[:i] + pts[i + 1:], K1, "rear", 1.0, None, 0.0,
                               1.0) for i, (x, y) in enumerate(pts)])
        p = p + 1.75 * dt * v
        if step >= 2 * steps // 3:
            r = np.hypot(p[:, 0], 0.5 * p[:, 1])
            inside = min(inside, float(np.min(np.minimum(r - 4.0, 11.0 - r))))
            d = np.hypot(p[:, None, 0] - p[None, :, 0], p[:, None, 1] - p[None, :, 1])
            pair = min(pair, float(d[np.triu_indices(n, 1)].min()))
    return inside, pair


@pytest.mark.parametrize("n, seed", [(5, 2), (5, 3), (8, 0), (8, 3)])
def test_crowded_followers_rest_well_inside_the_band_on_one_line(n: int, seed: int) -> None:
    """Pushed by their neighbours, followers rest where the spring starts. With its reach at
    half the half-width (1.75 m) they rest at least 1.47 m inside the band's edges, spaced
    more than dR_avoid, in a line round the rear of the ring. With the reach at a quarter (its
    floor before 798a674) they rested 0.86, 0.85, 1.01 and 0.61 m inside on these four (with
    the drift's yield; 0.46, 0.48, 0.98 and 0.45 without it), two or three stacked across the
    band, where a turn or a neighbour's pass takes one out."""
    inside, pair = _settle(n, seed)
    assert inside >= 1.4
    assert pair >= T1.dr_avoid
