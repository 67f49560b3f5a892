"""Enclosing ellipse of a convoy (paper section 4): containment with clearance, minimality for
its orientation and centre, and the elongated-vs-bunched behaviour."""

from __future__ import annotations

import numpy as np
import pytest
from fieldlib_helpers import seeds
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.formation import Ellipse, FormationParams, enclosing_ellipse, weighted_radius

T1 = FormationParams.table1()
CIRCLE = np.linspace(0, 2 * np.pi, 720, endpoint=False)


def _disc_boundaries(points: np.ndarray, clearance: float) -> np.ndarray:
    ring = clearance * np.column_stack((np.cos(CIRCLE), np.sin(CIRCLE)))
    return (points[:, None, :] + ring[None, :, :]).reshape(-1, 2)


def _convoy(seed: int) -> tuple[np.ndarray, float, float, float]:
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 12))
    heading = rng.uniform(-np.pi, np.pi)
    spread = 10.0 ** rng.uniform(-1, 2, 2)
    local = rng.normal(0, 1, (n, 2)) * spread
    c, s = np.cos(heading), np.sin(heading)
    pts = local @ np.array([[c, -s], [s, c]]).T + rng.uniform(-1e3, 1e3, 2)
    return pts, heading, float(rng.uniform(0, 5)), float(rng.uniform(0.1, 3))


@settings(max_examples=400, deadline=None)
@given(seeds)
def test_contains_every_point_with_clearance(seed):
    pts, heading, clearance, min_axis = _convoy(seed)
    e = enclosing_ellipse(pts, heading, clearance, min_axis)
    assert e.heading == heading
    assert e.a >= min_axis and e.b >= min_axis
    assert np.all(e.normalized_radius(_disc_boundaries(pts, clearance)) <= 1 + 1e-9)
    assert np.all(e.normalized_radius(pts) <= 1 + 1e-9)


def _brute_force_area(pts, heading, clearance, center) -> float:
    """Smallest a*b over a fine grid of a (same orientation and centre), discs as 720-gons."""
    c, s = np.cos(heading), np.sin(heading)
    q = _disc_boundaries(pts, clearance) - center
    x = c * q[:, 0] + s * q[:, 1]
    y = -s * q[:, 0] + c * q[:, 1]
    best = np.inf
    for a in np.abs(x).max() * np.geomspace(1.0 + 1e-9, 20.0, 4000):
        b = np.sqrt((y**2 / (1 - (x / a) ** 2)).max())
        best = min(best, a * b)
    return best


@pytest.mark.parametrize("seed", range(12))
def test_minimal_area_for_its_orientation_and_centre(seed):
    pts, heading, clearance, _ = _convoy(seed)
    clearance = max(clearance, 0.5)
    e = enclosing_ellipse(pts, heading, clearance, 1e-3)
    brute = _brute_force_area(pts, heading, clearance, e.center)
    # the 32-gon inflation costs at most 1/cos(pi/32) - 1 = 0.5 % per axis
    assert e.a * e.b <= brute * 1.011
    assert e.a * e.b >= brute * (1 - 1e-3)


def test_strung_out_convoy_is_elongated_bunched_is_near_circular():
    road = np.array([[0.0, 0.0], [15.0, 0.0], [30.0, 0.0]])  # three trucks 15 m apart, east
    strung = enclosing_ellipse(road, 0.0, 3.0, 2.0)
    assert strung.center == pytest.approx([15.0, 0.0])
    assert strung.a / strung.b > 3.0
    turn = np.array([[0.0, 0.0], [5.0, 0.0], [5.0, 5.0]])  # bunched up around a right angle
    bunched = enclosing_ellipse(turn, np.pi / 4, 3.0, 2.0)
    assert bunched.a / bunched.b < 1.3
    assert bunched.a * bunched.b < strung.a * strung.b


def test_single_truck_gives_a_circle_of_the_clearance():
    e = enclosing_ellipse(np.array([[4.0, -2.0]]), 0.3, 5.0, 1.0)
    assert e.center == pytest.approx([4.0, -2.0])
    assert e.a == pytest.approx(5.0, rel=6e-3) and e.b == pytest.approx(5.0, rel=6e-3)
    assert enclosing_ellipse(np.array([[4.0, -2.0]]), 0.3, 0.0, 1.0).a == 1.0


def test_params_give_the_ellipse_as_the_ring():
    e = enclosing_ellipse(np.array([[0.0, 0.0], [20.0, 10.0]]), 0.4, 4.0, 2.0)
    p = e.params(T1.replace(kappa=2.0, dr_avoid=3.0))
    assert (p.kappa, p.dr_avoid, p.dr_in, p.dr_out, p.eps) == (2.0, 3.0, 3.0, 4.0, 1e-4)
    t = np.linspace(0, 2 * np.pi, 50)
    local = np.column_stack((e.a * np.cos(t), e.b * np.sin(t)))
    c, s = np.cos(e.heading), np.sin(e.heading)
    world = local @ np.array([[c, -s], [s, c]]).T + e.center
    assert weighted_radius(world, e.center, e.heading, p) == pytest.approx(np.full(50, p.r_star))


@settings(max_examples=200, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(0.0, 10.0))
def test_axis_aligned_box_of_points_matches_the_two_point_optimum(heading, clearance):
    """Four corners of a 2hx x 2hy box: the optimum is a = sqrt(2) hx', b = sqrt(2) hy' only when
    clearance = 0; with clearance the discs need less (never more) than the grown box."""
    hx, hy = 6.0, 2.0
    local = np.array([[hx, hy], [-hx, hy], [hx, -hy], [-hx, -hy]])
    c, s = np.cos(heading), np.sin(heading)
    pts = local @ np.array([[c, -s], [s, c]]).T
    e = enclosing_ellipse(pts, heading, clearance, 0.1)
    if clearance == 0:
        assert e.a == pytest.approx(np.sqrt(2) * hx) and e.b == pytest.approx(np.sqrt(2) * hy)
    grown = 2.0 * (hx + clearance) * (hy + clearance)
    assert e.a * e.b <= grown * 1.011


def test_validation():
    with pytest.raises(ValueError, match="points"):
        enclosing_ellipse(np.empty((0, 2)), 0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="clearance"):
        enclosing_ellipse(np.zeros((1, 2)), 0.0, -1.0, 1.0)
    with pytest.raises(ValueError, match="min_semi_axis"):
        enclosing_ellipse(np.zeros((1, 2)), 0.0, 1.0, 0.0)
    with pytest.raises(ValueError, match="heading"):
        enclosing_ellipse(np.zeros((1, 2)), np.nan, 1.0, 1.0)
    assert isinstance(enclosing_ellipse(np.zeros((2, 2)), 0.0, 1.0, 1.0), Ellipse)
