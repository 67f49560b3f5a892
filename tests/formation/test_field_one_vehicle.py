"""The one-vehicle plain-float paths against the array paths: ``field_at`` / ``field_vector`` of
one point (docs/equations.md eqs 3, 5, 7-10, the second eq 12, 13-16), ``with_ring`` against a
validated copy (eqs 4, 5), and the enclosing ellipse of a list of points against the array one."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from fieldlib_helpers import formation_params, seeds, strict_numerics
from hypothesis import given, settings
from hypothesis import strategies as st

from companion.formation import (
    TANGENTIAL_MODES,
    FormationParams,
    avoidance_vector,
    enclosing_ellipse,
    field_vector,
    formation_vector,
)
from companion.formation.ellipse import _front_array, _front_small
from companion.formation.field import FieldConstants, field_at, field_constants

T1 = FormationParams.table1()


def _batch(p, c, phi, params, nb, mode) -> np.ndarray:
    """The array path for one point: a (1, 2) batch through formation_vector + avoidance_vector."""
    pts = np.asarray(p, dtype=float).reshape(1, 2)
    total = formation_vector(pts, c, phi, params, mode)
    if len(nb):
        total = total + avoidance_vector(pts, np.asarray(nb, dtype=float).reshape(-1, 2), params)
    return total[0]


def _boundary_points(params: FormationParams, c, phi, rng) -> list[tuple[float, float]]:
    """Points at the centre, on both formation axes, on the ring and on the band edges (eqs 4-8),
    near and very far (``r`` up to 1e250)."""
    cos, sin = math.cos(phi), math.sin(phi)

    def world(xr: float, yr: float) -> tuple[float, float]:
        return (c[0] + cos * xr - sin * yr, c[1] + sin * xr + cos * yr)

    r_star, g = params.r_star, params.gamma
    radii = [
        0.0,
        1e-300,
        r_star,
        r_star - params.dr_in,
        r_star + params.dr_out,
        r_star + params.band_half_width,
        1e6,
        1e250,
    ]
    out = [tuple(c)]
    for r in radii:
        out += [world(r, 0.0), world(-r, 0.0), world(0.0, r / g), world(0.0, -r / g)]
        t = rng.uniform(-np.pi, np.pi)
        out.append(world(r * math.cos(t), r * math.sin(t) / g))
    return out


def _neighbours(p, params: FormationParams, rng) -> list[list[float]]:
    """The point itself (distance 0), one exactly at the cutoff 2 dR_avoid (dropped), one at
    dR_avoid, and a few random ones around it."""
    x, y = p
    dr = params.dr_avoid
    nb = [[x, y], [x + 2.0 * dr, y], [x, y - dr]]
    for _ in range(int(rng.integers(0, 5))):
        nb.append([x + rng.normal(0.0, 1.5 * dr), y + rng.normal(0.0, 1.5 * dr)])
    return nb


@settings(max_examples=120, deadline=None)
@given(
    formation_params(),
    seeds,
    st.tuples(st.floats(-1e4, 1e4), st.floats(-1e4, 1e4)),
    st.floats(-10.0, 10.0),
)
def test_field_at_equals_the_array_path(params, seed, c, phi):
    rng = np.random.default_rng(seed)
    k = FieldConstants.of(params)
    pts = _boundary_points(params, c, phi, rng)
    pts += [tuple(q) for q in rng.uniform(-300.0, 300.0, (4, 2)) + np.asarray(c)]
    with strict_numerics():
        for p in pts:
            nb = _neighbours(p, params, rng) if abs(p[0]) + abs(p[1]) < 1e8 else []
            for mode in TANGENTIAL_MODES:
                ref = _batch(p, c, phi, params, nb, mode)
                got = field_at(p[0], p[1], c[0], c[1], phi, nb, k, mode)
                assert all(math.isfinite(v) for v in got)
                assert got == pytest.approx(tuple(ref), abs=1e-12)
                one = field_vector(np.array(p), np.array(c), phi, params, np.array(nb), None, mode)
                assert one.shape == (2,)
                assert one == pytest.approx(ref, abs=1e-12)


def test_field_constants_are_the_params_slopes_and_shared():
    k = field_constants(T1)
    assert k is field_constants(FormationParams.table1())
    assert (k.alpha_in, k.alpha_out, k.alpha_perp, k.alpha_avoid) == (
        T1.alpha_in,
        T1.alpha_out,
        T1.alpha_perp,
        T1.alpha_avoid,
    )
    assert (k.inner, k.outer, k.cutoff) == (4.0, 11.0, 10.0)


@given(formation_params(), st.floats(0.01, 1e4), st.floats(0.01, 100.0))
def test_with_ring_is_a_validated_replace(params, r_star, gamma):
    fast = params.with_ring(r_star, gamma)
    slow = params.replace(r_star=r_star, gamma=gamma)
    assert fast == slow
    assert dataclasses.asdict(fast) == dataclasses.asdict(slow)
    assert field_constants(fast) == field_constants(slow)


@pytest.mark.parametrize("bad", [0.0, -1.0, math.inf, math.nan])
def test_with_ring_rejects_a_bad_ring(bad):
    with pytest.raises(ValueError, match="r_star"):
        T1.with_ring(bad, 1.0)
    with pytest.raises(ValueError, match="gamma"):
        T1.with_ring(7.0, bad)


@settings(max_examples=120, deadline=None)
@given(seeds)
def test_ellipse_of_a_list_equals_the_array_path(seed):
    rng = np.random.default_rng(seed)
    n = int(rng.integers(1, 17))
    pts = rng.normal(0.0, 10.0 ** rng.uniform(-1, 2), (n, 2)) + rng.uniform(-1e3, 1e3, 2)
    if seed % 5 == 0:
        pts[: n // 2] = pts[0]  # repeated points
    heading = float(rng.uniform(-np.pi, np.pi))
    clearance = 0.0 if seed % 7 == 0 else float(rng.uniform(0.0, 12.0))
    m = float(rng.uniform(0.1, 25.0))
    c, s = math.cos(heading), math.sin(heading)
    small = _front_small(pts.tolist(), c, s, clearance, m * m)
    array = _front_array(pts, c, s, clearance, m * m)
    assert small == array
    listed = enclosing_ellipse([tuple(q) for q in pts.tolist()], heading, clearance, m)
    arrayed = enclosing_ellipse(pts, heading, clearance, m)
    assert (listed.a, listed.b, listed.heading) == (arrayed.a, arrayed.b, arrayed.heading)
    assert np.array_equal(listed.center, arrayed.center)
    assert listed.params(T1) == FormationParams.from_axes(
        arrayed.a, arrayed.b, kappa=1.0, dr_in=3.0, dr_out=4.0, dr_avoid=5.0, eps=1e-4
    )


def test_ellipse_of_a_list_is_validated_like_an_array():
    with pytest.raises(ValueError, match="finite"):
        enclosing_ellipse([(0.0, 0.0), (math.nan, 1.0)], 0.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="at least one"):
        enclosing_ellipse([], 0.0, 1.0, 1.0)
