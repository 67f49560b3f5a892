"""Formation frame, weighted radius, formation vector and total field (docs/equations.md eqs 3,
5, the second eq 12 and "Total")."""

from __future__ import annotations

import numpy as np
import pytest
from fieldlib_helpers import (
    coords,
    dense_avoidance,
    formation_params,
    headings,
    inward_normal_world,
    random_points,
    rot,
    seeds,
    strict_numerics,
)
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.formation import (
    TANGENTIAL_MODES,
    FormationParams,
    Obstacles,
    avoidance_vector,
    field_vector,
    formation_vector,
    n_perp,
    s_in,
    s_out,
    sgn,
    to_formation_frame,
    weighted_radius,
)

T1 = FormationParams.table1()
points = st.tuples(coords, coords)


def test_formation_frame_axes():
    c, phi = np.array([3.0, -2.0]), 0.7
    ahead = c + 5 * np.array([np.cos(phi), np.sin(phi)])
    left = c + 4 * np.array([-np.sin(phi), np.cos(phi)])
    out = to_formation_frame(np.array([ahead, left]), c, phi)
    assert out == pytest.approx(np.array([[5.0, 0.0], [0.0, 4.0]]), abs=1e-12)
    assert to_formation_frame(ahead, c, phi) == pytest.approx([5.0, 0.0], abs=1e-12)


@settings(max_examples=300, deadline=None)
@given(seeds, points, headings)
def test_formation_frame_is_r_minus_phi(seed, c, phi):
    pts = random_points(seed, 64)
    expect = (pts - np.array(c)) @ rot(-phi).T
    assert to_formation_frame(pts, c, phi) == pytest.approx(expect, abs=1e-9)


def test_weighted_radius_ring():
    t = np.linspace(0, 2 * np.pi, 73)
    a, b = T1.semi_axes
    ring = np.column_stack((a * np.cos(t), b * np.sin(t)))
    world = ring @ rot(1.1).T + np.array([10.0, 20.0])
    assert weighted_radius(world, [10.0, 20.0], 1.1, T1) == pytest.approx(np.full(73, 7.0))
    assert weighted_radius(np.array([0.0, 3.0]), [0, 0], 0.0, T1) == pytest.approx(1.5)


def _split(v, pts, c, phi, p):
    """Normal (along G+) and tangential (along Gperp) components of v."""
    g = inward_normal_world(pts, c, phi, p.gamma)
    gp = np.column_stack((-g[:, 1], g[:, 0]))
    return (v * g).sum(axis=1), (v * gp).sum(axis=1)


@settings(max_examples=400, deadline=None)
@given(formation_params(), seeds, points, headings, st.sampled_from(TANGENTIAL_MODES))
def test_normal_part_points_outward_inside_inward_outside(p, seed, c, phi, mode):
    """400 draws x 64 points: the normal part is S_in - S_out, < 0 inside R*, > 0 outside."""
    pts = random_points(seed, 64, scale=3 * max(p.semi_axes)) + np.array(c)
    pts = pts[np.hypot(*(pts - np.array(c)).T) > 1e-9]
    v = formation_vector(pts, c, phi, p, tangential=mode)
    r = weighted_radius(pts, c, phi, p)
    normal, tang = _split(v, pts, c, phi, p)
    assert normal == pytest.approx(s_in(r, p) - s_out(r, p), abs=1e-9)
    assert np.all(normal[r < p.r_star * (1 - 1e-6)] < 0)  # outward: against G+
    assert np.all(normal[r > p.r_star * (1 + 1e-6)] > 0)
    y_r = to_formation_frame(pts, c, phi)[:, 1]
    factor = {"rear": sgn(y_r, p), "front": -sgn(y_r, p), "cw": 1.0, "ccw": -1.0, "none": 0.0}
    assert tang == pytest.approx(factor[mode] * n_perp(r, p), abs=1e-9)


@settings(max_examples=300, deadline=None)
@given(formation_params(), points, headings)
def test_normal_part_vanishes_on_the_ring(p, c, phi):
    t = np.linspace(0, 2 * np.pi, 97)
    a, b = p.semi_axes
    pts = np.column_stack((a * np.cos(t), b * np.sin(t))) @ rot(phi).T + np.array(c)
    v = formation_vector(pts, c, phi, p)
    normal, tang = _split(v, pts, c, phi, p)
    assert np.all(np.abs(normal) < 1e-9)
    y_r = to_formation_frame(pts, c, phi)[:, 1]
    assert tang == pytest.approx(sgn(y_r, p), abs=1e-9)  # N_perp(R*) = 1


@settings(max_examples=300, deadline=None)
@given(
    formation_params(),
    seeds,
    points,
    headings,
    st.floats(-np.pi, np.pi),
    points,
    st.sampled_from(TANGENTIAL_MODES),
)
def test_translate_rotate_equivariance(p, seed, c, phi, theta, shift, mode):
    pts = random_points(seed, 40, scale=2 * max(p.semi_axes)) + np.array(c)
    # The centre is a singular point (any direction is a normal there) and near it the direction
    # is ill-conditioned (rounding of |c| ~ 1e3 moves it): keep a relative distance from it.
    pts = pts[np.hypot(*(pts - np.array(c)).T) > 1e-4 * (1.0 + np.hypot(*c) + np.hypot(*shift))]
    rmat, t = rot(theta), np.array(shift)
    v = field_vector(pts, c, phi, p, pts, tangential=mode)
    moved = pts @ rmat.T + t
    v2 = field_vector(moved, rmat @ np.array(c) + t, phi + theta, p, moved, tangential=mode)
    assert v2 == pytest.approx(v @ rmat.T, abs=1e-7)


@settings(max_examples=400, deadline=None)
@given(formation_params(), seeds)
def test_mirror_symmetry_and_rear_drift(p, seed):
    """SGN is odd in y_r, so the field at (x_r, -y_r) is the mirror image of the one at (x_r, y_r),
    and in "rear" mode the tangential part never moves a robot toward the front (x_r grows)."""
    pts = random_points(seed, 64, scale=2 * max(p.semi_axes))
    pts = pts[np.any(pts != 0, axis=1)]
    mirrored = pts * np.array([1.0, -1.0])
    v = formation_vector(pts, (0.0, 0.0), 0.0, p)
    assert formation_vector(mirrored, (0.0, 0.0), 0.0, p) == pytest.approx(
        v * np.array([1.0, -1.0]), abs=1e-12
    )
    r = weighted_radius(pts, (0.0, 0.0), 0.0, p)
    g = inward_normal_world(pts, (0.0, 0.0), 0.0, p.gamma)
    tangential = v - (s_in(r, p) - s_out(r, p))[:, None] * g
    assert np.all(tangential[:, 0] <= 1e-12)


def test_tangential_directions_on_table1_ring():
    top = np.array([0.0, 14.0])
    expect = {"rear": [-1, 0], "front": [1, 0], "cw": [1, 0], "ccw": [-1, 0], "none": [0, 0]}
    for mode, vec in expect.items():
        v = formation_vector(top, (0, 0), 0.0, T1, mode)
        assert v == pytest.approx(np.array(vec, dtype=float), abs=1e-4)
    with pytest.raises(ValueError, match="tangential"):
        formation_vector(top, (0, 0), 0.0, T1, "sideways")


@pytest.mark.parametrize("phi", [0.0, 0.4, -2.5])
def test_exact_centre_is_finite_and_outward_along_heading(phi):
    c = np.array([2.0, -1.0])
    with strict_numerics():
        v = formation_vector(c[None, :], c, phi, T1)
    assert np.all(np.isfinite(v))
    assert v[0] @ np.array([np.cos(phi), np.sin(phi)]) > 0.99


@pytest.mark.parametrize("scale", [0.0, 1e-300, 5e-324, 1e-6, 1e6, 1e12, 1e300])
@pytest.mark.parametrize("gamma", [0.01, 0.5, 1.0, 3.0, 100.0])
def test_no_warnings_or_nan_far_and_near(scale, gamma):
    p = T1.replace(gamma=gamma)
    ang = np.linspace(0, 2 * np.pi, 17)
    pts = scale * np.column_stack((np.cos(ang), np.sin(ang)))
    with strict_numerics():
        v = field_vector(pts, (0.0, 0.0), 0.3, p, pts, obstacles=[(pts[:3], 2.0, 1.0)])
        r = weighted_radius(pts, (0.0, 0.0), 0.3, p)
    assert np.all(np.isfinite(v)) and np.all(np.isfinite(r))
    assert np.all(np.hypot(*formation_vector(pts, (0, 0), 0.3, p).T) <= np.sqrt(2) + 1e-12)


def test_far_away_points_are_pulled_straight_in():
    far = np.array([[1e6, 0.0], [0.0, -1e6], [-7e5, 7e5]])
    v = formation_vector(far, (0.0, 0.0), 0.0, T1)
    g = inward_normal_world(far, (0.0, 0.0), 0.0, T1.gamma)
    assert v == pytest.approx(g, abs=1e-12)


@settings(max_examples=100, deadline=None)
@given(
    formation_params(),
    st.lists(points, min_size=1, max_size=20),
    points,
    headings,
    st.sampled_from(TANGENTIAL_MODES),
)
def test_batched_equals_per_point(p, pts, c, phi, mode):
    pts = np.array(pts, dtype=float)
    obs = [Obstacles(np.array([[0.0, 0.0], [5.0, 5.0]]), 3.0, 2.0)]
    batch = field_vector(pts, c, phi, p, pts, obstacles=obs, tangential=mode)
    form = formation_vector(pts, c, phi, p, tangential=mode)
    for i, q in enumerate(pts):
        assert field_vector(q, c, phi, p, pts, obs, mode) == pytest.approx(batch[i], abs=1e-12)
        assert formation_vector(q, c, phi, p, mode) == pytest.approx(form[i], abs=1e-12)
        assert weighted_radius(q, c, phi, p) == pytest.approx(
            weighted_radius(pts, c, phi, p)[i], abs=1e-12
        )


def test_total_is_the_sum_of_its_parts():
    rng = np.random.default_rng(3)
    pts = rng.uniform(-20, 20, (30, 2))
    rocks = rng.uniform(-20, 20, (5, 2))
    total = field_vector(pts, (1.0, 2.0), 0.5, T1, pts, obstacles=[(rocks, 3.0, 2.0)])
    parts = (
        formation_vector(pts, (1.0, 2.0), 0.5, T1)
        + dense_avoidance(pts, pts, T1.kappa, T1.dr_avoid, T1.eps)
        + dense_avoidance(pts, rocks, 3.0, 2.0, T1.eps)
    )
    assert total == pytest.approx(parts, abs=1e-12)
    assert field_vector(pts, (1.0, 2.0), 0.5, T1, None) == pytest.approx(
        formation_vector(pts, (1.0, 2.0), 0.5, T1)
    )
    assert avoidance_vector(pts, np.empty((0, 2)), T1) == pytest.approx(np.zeros((30, 2)))


def test_per_point_centres_and_headings_broadcast():
    pts = np.array([[1.0, 2.0], [8.0, -3.0]])
    cs = np.array([[0.0, 0.0], [5.0, 5.0]])
    hs = np.array([0.1, -1.2])
    v = formation_vector(pts, cs, hs, T1)
    for i in range(2):
        assert v[i] == pytest.approx(formation_vector(pts[i], cs[i], hs[i], T1))


def test_obstacles_validation():
    with pytest.raises(ValueError, match="kappa"):
        Obstacles(np.zeros((1, 2)), 0.0, 1.0)
    with pytest.raises(ValueError, match="dr"):
        Obstacles(np.zeros((1, 2)), 1.0, -1.0)
    with pytest.raises(ValueError, match="points"):
        formation_vector(np.zeros((3, 3)), (0, 0), 0.0, T1)
