"""The judgement on truth (docs/metrics.md): the band on true positions, invalid estimates out
of the band, the convergence rule's dip budget and late-convergence rule, pair distances from
first reaching the band, and the widths the followers steered by. Each case is a synthetic trace
whose answer is known, built so that a laxer rule (the followers' own estimates, invalid samples
left out, no dip budget, pairs from the start, default widths) would flatter it."""

from __future__ import annotations

import math

import numpy as np
import pytest
from synth_traces import Params, make_trace

from sitl import metrics

P = Params()
OUT = P.r_star + P.dr_out + 2.0  # a weighted radius outside the band


def entering_at(t_in):
    """Weighted radius outside the band before ``t_in`` and on R* from ``t_in``, every follower."""

    def radius(k, t):
        return np.where(t < t_in, OUT, P.r_star)

    return radius


def with_dips(t_in, dips, who=(0,)):
    """``entering_at(t_in)`` with followers ``who`` out of the band during each ``(start, length)``
    of ``dips`` (samples ``start <= t < start + length``, 10 Hz)."""

    def radius(k, t):
        r = entering_at(t_in)(k, t)
        if k in who:
            for start, length in dips:
                r = np.where((t >= start - 1e-9) & (t < start + length - 1e-9), OUT, r)
        return r

    return radius


def test_five_percent_of_samples_in_the_band_is_not_converged():
    """In the band one sample in twenty: every excursion is a 1.9 s "dip", which the rule before
    tolerated (converged at 0 s); here they total 95 % of the run."""

    def radius(k, t):
        sample = np.round(t * 10).astype(int)
        return np.where(sample % 20 == 0, P.r_star, OUT)

    m = metrics.compute(make_trace(n=1, duration=100.0, radius_fn=radius), P)
    assert m["converged"] is False
    assert m["convergence_time_s"] is None
    assert m["band_occupancy"] == pytest.approx(51 / 1001)  # all samples when not converged
    assert m["band_reached_time_s"] == 0.0
    assert m["vehicles"][10]["convergence_time_s"] is None


def test_one_excursion_of_3_s_restarts_the_clock():
    m = metrics.compute(make_trace(n=3, radius_fn=with_dips(20.0, [(50.0, 3.0)])), P)
    assert m["convergence_time_s"] == pytest.approx(53.0)
    assert m["band_occupancy"] == 1.0
    assert m["band_reached_time_s"] == pytest.approx(20.0)


@pytest.mark.parametrize(("length", "expected"), [(2.0, 20.0), (2.1, 52.1)])
def test_a_dip_of_2_s_on_float_time_stamps_is_tolerated(length, expected):
    """20 samples out at 10 Hz on ``np.arange`` stamps (50.0000000001 - 51.9999999...): a 2 s dip
    from its first bad sample to the first good one, tolerated; 21 samples are 2.1 s, not."""
    m = metrics.compute(make_trace(n=3, radius_fn=with_dips(20.0, [(50.0, length)])), P)
    assert m["convergence_time_s"] == pytest.approx(expected)


def test_many_short_dips_totalling_over_10_percent_of_the_run_are_not_converged():
    """1.9 s dips every 15 s from 30 s to the end of a 300 s run: each one short enough, together
    36 s (12 % of the run). A few of them (three) fit the 5 % budget."""
    many = [(30.0 + 15.0 * j, 1.9) for j in range(18)]
    assert sum(d for _, d in many) / 300.0 > 0.10
    m = metrics.compute(make_trace(n=3, duration=300.0, radius_fn=with_dips(20.0, many)), P)
    assert m["converged"] is False
    assert m["convergence_time_s"] is None
    few = many[:3]
    m = metrics.compute(make_trace(n=3, duration=300.0, radius_fn=with_dips(20.0, few)), P)
    assert m["convergence_time_s"] == pytest.approx(20.0)


@pytest.mark.parametrize(
    ("t_in", "converged"), [(95.0, False), (90.0, False), (89.9, True), (85.0, True)]
)
def test_convergence_in_the_last_10_percent_is_not_convergence(t_in, converged):
    m = metrics.compute(make_trace(n=3, duration=100.0, radius_fn=entering_at(t_in)), P)
    assert m["converged"] is converged
    assert m["convergence_time_s"] == (pytest.approx(t_in) if converged else None)
    assert m["band_reached_time_s"] == pytest.approx(t_in)


def test_an_invalid_estimate_is_out_of_the_band():
    """Three followers truly on the ring; follower 10 has no position fix before 30 s: those
    samples are observed and out of the band (occupancy 2/3 < 0.9, so convergence at 30 s), and
    the follower with no fix all run has occupancy 0, not "unobserved"."""

    def no_fix_before_30(k, t, xy):
        return np.where(((k == 0) & (t < 30.0 - 1e-9))[:, None], np.nan, xy)

    tr = make_trace(n=3, estimate_fn=no_fix_before_30)
    m = metrics.compute(tr, P)
    assert m["convergence_time_s"] == pytest.approx(30.0)
    assert m["convergence_time_s_estimate"] == pytest.approx(30.0)
    assert m["no_fix_samples"] == 300
    assert m["vehicles"][10]["no_fix_samples"] == 300
    assert m["band_occupancy_all"] == pytest.approx(1 - 300 / 3003)
    assert m["band_occupancy_all_estimate"] == pytest.approx(1 - 300 / 3003)
    assert m["vehicles"][10]["convergence_time_s"] == pytest.approx(30.0)

    def never(k, t, xy):
        return np.full_like(xy, np.nan)

    m = metrics.compute(make_trace(n=1, estimate_fn=never), P)
    assert m["band_occupancy"] == 0.0 and m["band_occupancy_estimate"] == 0.0
    assert m["converged"] is False and m["band_samples"] == 1001
    assert m["vehicles"][10]["band_occupancy"] == 0.0


def test_a_pair_that_touched_before_convergence_counts():
    """Followers reach the band at 20 s, converge at 53 s (a 3 s excursion at 50 s); followers 10
    and 11 pass 1 m apart at 30 s, after first reaching the band: that is the closest pair."""
    tr = make_trace(n=3, radius_fn=with_dips(20.0, [(50.0, 3.0)]))
    v10, v11 = tr.vehicles[10], tr.vehicles[11]
    i = int(np.argmin(np.abs(v10.times - 30.0)))
    v11.position[i, :2] = v10.position[i, :2] + [1.0, 0.0]
    m = metrics.compute(tr, P)
    assert m["convergence_time_s"] == pytest.approx(53.0)
    assert m["min_pair_distance_m"] == pytest.approx(1.0)
    assert m["min_pair_distance_over_avoid"] == pytest.approx(1.0 / P.dr_avoid)
    assert m["vehicles"][10]["min_pair_distance_m"] == pytest.approx(1.0)
    assert m["vehicles"][12]["min_pair_distance_m"] > 5.0


def _in_band_fraction(xy, center, gamma):
    """Eq 5/6 written out for a circle-free check: heading 0, ``xy`` (K, 2) against ``center``."""
    r = np.sqrt((xy[:, 0] - center[0]) ** 2 + gamma**2 * (xy[:, 1] - center[1]) ** 2)
    return float(np.mean((r >= P.r_star - P.dr_in) & (r <= P.r_star + P.dr_out)))


def test_the_band_is_judged_on_truth_when_the_followers_gps_is_biased():
    """Each follower steers its GPS estimate onto the ring, but the estimates read 6 m east of
    the truth: in the followers' own view all is well (Fig. 12), on the truth not."""
    bias = np.array([6.0, 0.0])
    tr = make_trace(n=6, estimate_fn=lambda k, t, xy: xy)
    for k in range(6):
        v = tr.vehicles[10 + k]
        v.extra["estimate"] = v.position.copy()
        v.position[:, :2] -= bias  # the truth is 6 m west of what the follower believes
    m = metrics.compute(tr, P)
    truth = np.array([tr.vehicles[10 + k].position[0, :2] for k in range(6)])
    want = _in_band_fraction(truth, np.zeros(2), P.gamma)
    assert 0.0 < want < 0.9
    assert m["band_occupancy_all"] == pytest.approx(want)
    assert m["converged"] is False
    assert m["band_occupancy_estimate"] == 1.0
    assert m["converged_estimate"] is True
    assert m["gps_error_rms_m"] == pytest.approx(6.0)


def test_the_band_is_centred_on_the_alphas_true_position_not_its_broadcast():
    """The alpha's broadcast centre is 5 m north of where it is (its GPS error); followers truly
    on the ring around the alpha, with perfect GPS: truth in the band, their own view not."""
    tr = make_trace(
        n=6, gamma_fn=lambda t: np.ones(len(t)),
        broadcast_offset_fn=lambda t: np.tile([0.0, 5.0], (len(t), 1)),
    )  # fmt: skip
    m = metrics.compute(tr, P)
    assert m["band_occupancy"] == 1.0 and m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["band_reference"] == "alpha"
    assert m["formation_center_error_rms_m"] == pytest.approx(5.0)
    truth = np.array([tr.vehicles[10 + k].position[0, :2] for k in range(6)])
    seen = _in_band_fraction(truth, np.array([0.0, 5.0]), 1.0)
    assert m["band_occupancy_all_estimate"] == pytest.approx(seen)
    assert seen < 1.0


def test_with_a_convoy_the_band_is_centred_on_the_trucks_enclosing_ellipse():
    """No alpha: three trucks in a row along x (heading 0) whose bounding-box middle is the
    ring's centre; the lead broadcasts a centre 4 m off (its peers' positions are stale)."""

    def truck(x0, y0):
        return lambda t: np.column_stack([x0 + t, np.full(len(t), y0)])

    tr = make_trace(
        n=8, alpha=False, gamma_fn=lambda t: np.full(len(t), 0.5),
        params=Params(r_star=40.0, dr_in=3.0, dr_out=4.0),
        center_fn=lambda t: np.column_stack([t + 15.0, np.full(len(t), 1.0)]),
        convoy=[truck(0.0, 0.0), truck(15.0, 2.0), truck(30.0, 1.0)],
        broadcast_offset_fn=lambda t: np.tile([4.0, 0.0], (len(t), 1)),
    )  # fmt: skip
    m = metrics.compute(tr, P)
    assert m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["band_reference"] == "convoy"
    assert m["formation_center_error_rms_m"] == pytest.approx(4.0)
    assert m["rms_radial_error_m_estimate"] > 1.0


def test_convoy_center_is_the_enclosing_ellipse_centre():
    formation = pytest.importorskip("companion.formation")
    rng = np.random.default_rng(3)
    pts = rng.normal(scale=20.0, size=(5, 40, 2))  # 5 trucks, 40 samples
    heading = rng.uniform(-math.pi, math.pi, 40)
    pts[2, 7] = np.nan  # truck 2 absent at sample 7
    got = metrics.convoy_center(pts, heading)
    for k in range(40):
        present = pts[:, k][np.isfinite(pts[:, k]).all(axis=1)]
        want = formation.enclosing_ellipse(present, heading[k], 5.0, 3.0).center
        np.testing.assert_allclose(got[k], want, atol=1e-9)
    assert np.isnan(metrics.convoy_center(np.full((2, 1, 2), np.nan), np.zeros(1))).all()


def test_the_widths_the_followers_steered_by_are_judged_per_sample():
    """The broadcast dR_out narrows from 4 to 3 m at 50 s and dR_avoid grows from 5 to 10 m:
    followers at R* + 3.5 m are in the band before and out after; the configured params do not
    change that; the closest pair is judged against the dR_avoid of its sample."""

    def widths(t):
        late = t >= 50.0 - 1e-9
        return np.full(len(t), 3.0), np.where(late, 3.0, 4.0), np.where(late, 10.0, 5.0)

    def radius(k, t):
        return np.full(len(t), P.r_star + 3.5)

    tr = make_trace(n=3, radius_fn=radius, widths_fn=widths, gamma_fn=lambda t: np.ones(len(t)))
    m = metrics.compute(tr, Params(dr_out=10.0))
    assert m["band_occupancy_all"] == pytest.approx(500 / 1001)
    assert m["converged"] is False
    assert (m["band_outer_m"], m["band_outer_min_m"], m["band_outer_max_m"]) == (4.0, 3.0, 4.0)
    assert (m["dr_avoid_m"], m["dr_avoid_min_m"], m["dr_avoid_max_m"]) == (5.0, 5.0, 10.0)
    d = 2 * 10.5 * math.sin(math.pi / 3)  # three followers evenly on a 10.5 m circle
    assert m["min_pair_distance_m"] == pytest.approx(d)
    assert m["min_pair_distance_over_avoid"] == pytest.approx(d / 10.0)


def test_the_world_records_the_widths_of_the_formation_in_use():
    """``World._formation_trace`` takes the ring and widths from the formation each follower
    steered by (its ``params``), not from the configuration, per recording tick."""
    formation = pytest.importorskip("companion.formation")
    from companion.ugv.core import FormationTarget
    from sitl.world import World

    wide = formation.FormationParams.table1()
    narrow = formation.FormationParams(7.0, 0.5, 1.0, 1.0, 2.0, 6.0, 1e-4)
    world = World.__new__(World)
    world.formation_log = [
        (0.1, None),
        (0.2, FormationTarget(np.array([1.0, 2.0]), 0.3, wide)),
        (0.3, None),
        (0.4, FormationTarget(np.array([2.0, 2.0]), 0.4, narrow)),
    ]
    f = world._formation_trace()
    np.testing.assert_array_equal(f.times, [0.2, 0.3, 0.4])
    np.testing.assert_array_equal(f.dr_in, [3.0, 3.0, 1.0])
    np.testing.assert_array_equal(f.dr_out, [4.0, 4.0, 2.0])
    np.testing.assert_array_equal(f.dr_avoid, [5.0, 5.0, 6.0])
    np.testing.assert_array_equal(f.center[-1], [2.0, 2.0])
