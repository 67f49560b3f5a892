"""sitl.metrics on synthetic traces whose answers are known in closed form."""

from __future__ import annotations

import json

import numpy as np
import pytest
from synth_traces import Params, make_trace, make_vehicle, ring_point

from sitl import metrics
from sitl.trace import FormationTrace, Trace

P = Params()


def test_robots_on_the_ring_occupy_the_band_fully():
    m = metrics.compute(make_trace(n=3), P)
    assert m["band_occupancy"] == 1.0
    assert m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["convergence_time_s"] == 0.0
    assert m["converged"] is True
    assert m["followers"] == 3
    json.dumps(m)  # JSON-ready as it is


def test_two_followers_one_always_out_is_half_occupancy_and_never_converged():
    out = P.r_star + P.dr_out + 1.0

    def radius(k, t):
        return np.full(len(t), P.r_star if k == 0 else out)

    m = metrics.compute(make_trace(n=2, radius_fn=radius), P)
    assert m["converged"] is False
    assert m["convergence_time_s"] is None
    assert m["band_occupancy"] == pytest.approx(0.5)
    assert m["rms_radial_error_m"] == pytest.approx(np.sqrt(0.5 * (out - P.r_star) ** 2))
    assert m["vehicles"][10]["band_occupancy"] == 1.0
    assert m["vehicles"][11]["band_occupancy"] == 0.0


def test_outside_the_band_half_the_time():
    """A robot out of the band during the first half: converged at the half, occupancy 1 after
    it, half the samples of the whole run in the band, and all of them after the first 60 s."""

    def radius(k, t):
        return np.where(t < 50.0, P.r_star - P.dr_in - 0.5, P.r_star)

    tr = make_trace(n=1, duration=99.9, radius_fn=radius)
    m = metrics.compute(tr, P)
    assert m["convergence_time_s"] == pytest.approx(50.0)
    assert m["band_occupancy"] == 1.0
    assert m["band_occupancy_all"] == pytest.approx(0.5)
    assert m["band_occupancy_whole_run"] == 1.0
    assert m["band_reached_time_s"] == pytest.approx(50.0)
    assert m["vehicles"][10]["convergence_time_s"] == pytest.approx(50.0)


def test_band_edges_are_inclusive():
    edges = [P.r_star - P.dr_in, P.r_star + P.dr_out]

    def radius(k, t):
        return np.full(len(t), edges[k])

    m = metrics.compute(make_trace(n=2, radius_fn=radius, gamma_fn=lambda t: np.ones(len(t))), P)
    assert m["band_occupancy"] == 1.0


def entering_at_20(k, t):
    """Approach from outside, r = R* + dR_out + (20 - t)/2 before t = 20, on R* from t = 20."""
    return np.where(t < 20.0, P.r_star + P.dr_out + 0.5 * (20.0 - t) + 1e-6, P.r_star)


def test_convergence_time_of_a_trace_entering_the_band_at_20s():
    m = metrics.compute(make_trace(n=3, radius_fn=entering_at_20), P)
    assert m["convergence_time_s"] == pytest.approx(20.0)
    assert m["band_occupancy"] == 1.0
    assert m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-9)
    assert m["band_occupancy_all"] == pytest.approx(801 / 1001)


@pytest.mark.parametrize(("dip_s", "expected"), [(1.0, 20.0), (1.9, 20.0), (3.0, 53.0)])
def test_short_dips_are_ignored_long_ones_reset_convergence(dip_s, expected):
    def radius(k, t):
        r = entering_at_20(k, t)
        dip = (t >= 50.0) & (t < 50.0 + dip_s - 1e-9)
        return np.where(dip & (k == 0), P.r_star + P.dr_out + 2.0, r)

    m = metrics.compute(make_trace(n=3, radius_fn=radius), P)
    assert m["convergence_time_s"] == pytest.approx(expected)
    samples_out = round(dip_s * 10) if expected == 20.0 else 0
    assert m["band_occupancy"] == pytest.approx(1 - samples_out / (3 * m["band_samples"] / 3))


def test_convergence_time_function_rules():
    t = np.arange(100.0)
    assert metrics.convergence_time(t, np.ones(100)) == 0.0
    assert metrics.convergence_time(t, np.r_[np.ones(99), 0.0]) is None  # ends below
    assert metrics.convergence_time(t, np.r_[0.0, np.ones(99)]) == 1.0  # start is no dip
    occ = np.r_[np.ones(40), 0.5, np.ones(59)]
    assert metrics.convergence_time(t, occ, max_dip_s=1.0) == 0.0
    assert metrics.convergence_time(t, occ, max_dip_s=0.0) == 41.0
    assert metrics.convergence_time(t, np.full(100, np.nan)) is None
    # one-second dips at 40, 50, ..., 90. Candidate (dips after it, 5 % of the rest): 0 (6 s,
    # 4.95 s), 41 (5 s, 2.9 s), 51 (4, 2.4), 61 (3, 1.9), 71 (2, 1.4), 81 (1, 0.9): too many
    # dips; 91 (none) lies in the last 10 % of the run (from 89.1 s): not converged.
    dips = np.ones(100)
    dips[40:100:10] = 0.0
    assert metrics.convergence_time(t, dips) is None
    # the same dips allowed by a larger budget: converged at the first sample
    assert metrics.convergence_time(t, dips, max_dip_fraction=0.1) == 0.0


def test_moving_rotating_reshaping_formation_is_followed_exactly():
    """Centre on a curve, heading turning, gamma changing; followers exactly on each instant's
    ring: occupancy 1 and no radial error. The same positions judged against a formation that
    does not rotate are wrong, which proves the heading is used."""

    def center(t):
        return np.column_stack([2.0 * t, 30.0 * np.sin(t / 20.0)])

    def heading(t):
        return 0.05 * t

    def gamma(t):
        return 0.5 + 0.3 * np.sin(t / 15.0)

    tr = make_trace(n=5, center_fn=center, heading_fn=heading, gamma_fn=gamma)
    m = metrics.compute(tr, P)
    assert m["band_occupancy"] == 1.0
    assert m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-9)

    still = FormationTrace(
        tr.formation.times,
        tr.formation.center,
        np.zeros_like(tr.formation.heading),
        tr.formation.r_star,
        tr.formation.gamma,
        3.0,
        4.0,
        5.0,
    )
    wrong = metrics.compute(Trace(tr.vehicles, still), P)
    assert wrong["rms_radial_error_m"] > 2.0


def test_formation_at_a_coarser_rate_is_interpolated():
    """The formation recorded at 2 Hz, followers at 10 Hz: linear centre and heading are
    interpolated exactly, and the heading wraps through +-pi without a jump."""
    tr = make_trace(
        n=3,
        center_fn=lambda t: np.column_stack([t, -0.5 * t]),
        heading_fn=lambda t: np.pi - 0.5 + 0.01 * t,  # crosses pi at t = 50
    )
    f = tr.formation
    sel = slice(None, None, 5)
    wrapped = np.angle(np.exp(1j * f.heading[sel]))
    tr.formation = FormationTrace(
        f.times[sel], f.center[sel], wrapped, f.r_star[sel], f.gamma[sel], 3.0, 4.0, 5.0
    )
    m = metrics.compute(tr, P)
    assert m["rms_radial_error_m"] == pytest.approx(0.0, abs=1e-6)


def test_samples_outside_the_formation_span_and_late_joiners_are_excluded():
    tr = make_trace(n=2, duration=100.0)
    v = tr.vehicles[11]
    keep = v.times >= 40.0
    tr.vehicles[11] = make_vehicle(11, "rover", "beta", v.times[keep], v.position[keep, :2])
    f = tr.formation
    late = f.times >= 10.0
    tr.formation = FormationTrace(
        f.times[late], f.center[late], f.heading[late], f.r_star[late], f.gamma[late], 3, 4, 5
    )
    m = metrics.compute(tr, P)
    assert m["band_occupancy"] == 1.0
    assert m["band_samples"] == 901 + 601
    assert m["convergence_time_s"] == pytest.approx(10.0)


def test_pair_distances_known_geometry():
    """Circle (gamma 1): follower 10 fixed at angle 0; follower 11 at 90 deg until t = 50, then
    at 180 deg. After convergence (t = 0) every sample counts."""
    t = np.arange(0.0, 100.0 + 1e-9, 0.1)
    zero = np.zeros((len(t), 2))
    a = ring_point(np.zeros(len(t)), 7.0, 1.0, zero, np.zeros(len(t)))
    theta_b = np.where(t < 50.0, np.pi / 2, np.pi)
    b = ring_point(theta_b, 7.0, 1.0, zero, np.zeros(len(t)))
    f = FormationTrace(t, zero, np.zeros(len(t)), np.full(len(t), 7.0), np.ones(len(t)), 3, 4, 5)
    tr = Trace(
        {10: make_vehicle(10, "rover", "beta", t, a), 11: make_vehicle(11, "rover", "beta", t, b)},
        f,
    )
    m = metrics.compute(tr, P)
    d = np.where(t < 50.0, 7.0 * np.sqrt(2.0), 14.0)
    assert m["min_pair_distance_m"] == pytest.approx(7.0 * np.sqrt(2.0))
    assert m["p5_pair_distance_m"] == pytest.approx(np.percentile(d, 5))
    assert m["min_pair_distance_all_m"] == pytest.approx(7.0 * np.sqrt(2.0))
    assert m["min_pair_distance_over_avoid"] == pytest.approx(7.0 * np.sqrt(2.0) / 5.0)
    assert m["vehicles"][10]["min_pair_distance_m"] == pytest.approx(7.0 * np.sqrt(2.0))


def test_close_pairs_before_first_reaching_the_band_only_count_in_the_all_time_minimum():
    def radius(k, t):
        return entering_at_20(k, t)

    tr = make_trace(n=3, radius_fn=radius)
    # make followers 10 and 11 meet (1 m apart) at t = 5, before they first reach the band (20)
    v10, v11 = tr.vehicles[10], tr.vehicles[11]
    i = int(np.argmin(np.abs(v10.times - 5.0)))
    v11.position[i, :2] = v10.position[i, :2] + [1.0, 0.0]
    m = metrics.compute(tr, P)
    assert m["min_pair_distance_all_m"] == pytest.approx(1.0)
    assert m["min_pair_distance_m"] > 5.0
    assert m["vehicles"][11]["min_pair_distance_all_m"] == pytest.approx(1.0)


def test_spacing_uniformity():
    even = make_trace(n=6, gamma_fn=lambda t: np.ones(len(t)))
    assert metrics.compute(even, P)["spacing_uniformity"] == pytest.approx(0.0, abs=1e-6)
    # gaps of 90, 90 and 180 degrees on a circle: mean 120, std sqrt(1800)
    t = np.arange(0.0, 10.0 + 1e-9, 0.1)
    zero = np.zeros((len(t), 2))
    f = FormationTrace(t, zero, np.zeros(len(t)), np.full(len(t), 7.0), np.ones(len(t)), 3, 4, 5)
    vs = {}
    for k, ang in enumerate((0.0, np.pi / 2, np.pi)):
        xy = ring_point(np.full(len(t), ang), 7.0, 1.0, zero, np.zeros(len(t)))
        vs[10 + k] = make_vehicle(10 + k, "rover", "beta", t, xy)
    m = metrics.compute(Trace(vs, f), P)
    assert m["spacing_uniformity"] == pytest.approx(np.sqrt(1800.0) / 120.0, rel=1e-6)


def test_spacing_on_an_ellipse_uses_arc_length():
    """Four followers at the vertices of an ellipse with gamma 0.5 (a = 7, b = 14): the four arcs
    between neighbouring vertices are equal, so the spacing is uniform."""
    tr = make_trace(n=4, params=Params(gamma=0.5))
    for k in range(4):
        v = tr.vehicles[10 + k]
        theta = np.full(len(v.times), k * np.pi / 2)
        v.position[:, :2] = ring_point(theta, 7.0, 0.5, tr.formation.center, tr.formation.heading)
    assert metrics.compute(tr, P)["spacing_uniformity"] == pytest.approx(0.0, abs=1e-6)


def test_convoy_distance_and_clearance():
    """A convoy truck driving along y = 0 while the followers ring the origin (circle R* 7)."""

    def truck(t):
        return np.column_stack([-50.0 + t, np.zeros(len(t))])

    tr = make_trace(n=4, gamma_fn=lambda t: np.ones(len(t)), convoy=[truck], clearance=3.0)
    m = metrics.compute(tr, P)
    # followers at eccentric anomalies 0.3 + k pi/2 on a 7 m circle; the truck passes through
    # the centre, so the closest approach is the perpendicular distance 7 sin(0.3)
    assert m["convoy_min_distance_m"] == pytest.approx(7.0 * np.sin(0.3), abs=0.06)
    assert m["convoy_clearance_entered"] is True
    assert m["convoy_intrusions"] > 0
    assert m["convoy_clearance_margin_m"] == pytest.approx(7.0 * np.sin(0.3) - 3.0, abs=0.06)
    tr.convoy_clearance_m = 1.0
    m = metrics.compute(tr, P)
    assert m["convoy_clearance_entered"] is False
    assert m["convoy_intrusions"] == 0
    assert "convoy_min_distance_m" in m["vehicles"][10]
    assert "convoy_min_distance_m" not in metrics.compute(make_trace(n=2), P)


def test_leader_hover_and_waypoints():
    m = metrics.compute(make_trace(n=2), P)
    assert m["leader_sysid"] == 1
    assert m["hover_rms_horizontal_m"] == pytest.approx(0.3)
    assert m["hover_rms_vertical_m"] == pytest.approx(0.4)
    assert m["waypoint_min_distance_m"] == pytest.approx([0.0, 5.0])
    assert m["waypoint_miss_m"] == pytest.approx(5.0)
    assert m["waypoint_miss_horizontal_m"] == pytest.approx(0.0)
    assert m["vehicles"][1]["hover_rms_vertical_m"] == pytest.approx(0.4)
    assert m["vehicles"][1]["role"] == "alpha"


def test_landing_is_judged_on_the_true_height_and_a_crash_is_no_landing():
    t = np.arange(0.0, 60.0, 0.1)
    z = np.interp(t, [0.0, 10.0, 20.0, 40.0, 50.0], [0.2, 0.2, 10.0, 10.0, 0.3])
    landed = metrics.landing_metrics(make_vehicle(1, "heli", "alpha", t, np.zeros((len(t), 2)),
                                                  z))
    assert landed["landed"] is True
    assert 49.0 < landed["touchdown_time_s"] < 49.2      # 1 m above the pad on the way down
    still_up = metrics.landing_metrics(
        make_vehicle(1, "heli", "alpha", t, np.zeros((len(t), 2)),
                     np.interp(t, [0.0, 10.0, 20.0], [0.2, 0.2, 10.0])))
    assert still_up == {"landed": False, "touchdown_time_s": None}
    wreck = make_vehicle(1, "heli", "alpha", t, np.zeros((len(t), 2)), z,
                         {"crashed": t > 45.0})
    assert metrics.landing_metrics(wreck)["landed"] is False
    never = make_vehicle(1, "heli", "alpha", t, np.zeros((len(t), 2)), np.full(len(t), 0.2))
    assert metrics.landing_metrics(never)["landed"] is False
    assert metrics.compute(make_trace(n=2), P)["landed"] is False    # hovering at 5 m


def test_radio_delivery_and_gaps():
    m = metrics.compute(make_trace(n=2), P)
    assert m["radio_delivery_ratio"] == pytest.approx(0.975)
    assert m["radio_min_delivery_ratio"] == pytest.approx(0.95)
    assert m["radio_longest_gap_s"] == pytest.approx(1.5)
    assert m["radio_links"][0] == {
        "src": 1,
        "dst": 10,
        "sent": 1000,
        "delivered": 950,
        "delivery_ratio": 0.95,
        "longest_gap_s": 1.5,
    }


def test_ellipse_axis_ratio_through_a_turn():
    """gamma 2 (a = 2b) narrowing to 1.2 around t = 150 and back."""

    def gamma(t):
        return 2.0 - 0.8 * np.exp(-(((t - 150.0) / 20.0) ** 2))

    m = metrics.compute(make_trace(n=3, duration=300.0, gamma_fn=gamma), P)
    assert m["ellipse_axis_ratio_start"] == pytest.approx(2.0, abs=1e-6)
    assert m["ellipse_axis_ratio_min"] == pytest.approx(1.2, abs=1e-6)
    assert m["ellipse_axis_ratio_drop"] == pytest.approx(0.4, abs=1e-6)
    assert m["ellipse_axis_ratio_change"] == pytest.approx(0.4, abs=1e-6)
    assert m["ellipse_axis_ratio_recovery"] == pytest.approx(1.0, abs=1e-6)


def test_recorded_widths_win_and_params_are_only_the_fallback():
    """The widths the followers steered by (recorded) are the ones judged; ``params`` fills in
    a width only where the trace recorded none, and with neither compute refuses."""
    tr = make_trace(n=2)
    assert metrics.band_widths(tr) == metrics.BandWidths(3.0, 4.0, 5.0)
    assert metrics.band_widths(tr, Params(dr_in=1.0)) == metrics.BandWidths(3.0, 4.0, 5.0)
    assert metrics.compute(tr)["band_occupancy"] == 1.0
    f = tr.formation
    tr.formation = FormationTrace(f.times, f.center, f.heading, f.r_star, f.gamma, None, 4.0, 5.0)
    assert metrics.band_widths(tr, Params(dr_in=1.0)) == metrics.BandWidths(1.0, 4.0, 5.0)
    assert metrics.compute(tr, Params(dr_in=1.0))["band_inner_m"] == 1.0
    with pytest.raises(ValueError, match="dr_in"):
        metrics.compute(tr)


def test_single_follower_and_no_followers_do_not_crash():
    one = metrics.compute(make_trace(n=1), P)
    assert one["min_pair_distance_m"] is None
    assert one["spacing_uniformity"] is None
    none = metrics.compute(make_trace(n=0), P)
    assert none["band_occupancy"] is None
    assert none["convergence_time_s"] is None
    json.dumps(none)


def test_convoy_size_run_is_judged_on_the_convoy():
    """40 followers, 300 s at 10 Hz (twice the convoy scenario's rate), three convoy trucks
    leading (no alpha: the true centre is the trucks' enclosing-ellipse centre, computed per
    sample). How fast is not asked here: timing belongs in benchmarks/ (this test's former
    1 s bound failed at 4.1 s in a clean-clone run at nice 19 beside two campaigns)."""

    def truck(offset):
        return lambda t: np.column_stack([2.0 * t + offset, np.zeros(len(t))])

    tr = make_trace(
        n=40,
        duration=300.0,
        kind="heli",
        params=Params(r_star=30.0, gamma=2.0),
        center_fn=lambda t: np.column_stack([2.0 * t + 15.0, np.zeros(len(t))]),
        convoy=[truck(0.0), truck(15.0), truck(30.0)],
        clearance=10.0,
        alpha=False,
    )
    m = metrics.compute(tr, P)
    assert m["band_reference"] == "convoy"
    assert m["band_occupancy"] == 1.0
    assert len(m["vehicles"]) == 43


def test_accepts_the_formation_library_params():
    formation = pytest.importorskip("companion.formation")
    table1 = formation.FormationParams.table1()
    m = metrics.compute(make_trace(n=3), table1)
    assert m["band_inner_m"] == table1.dr_in and m["dr_avoid_m"] == table1.dr_avoid
    assert m["band_occupancy"] == 1.0


def test_weighted_radius_agrees_with_the_formation_library():
    formation = pytest.importorskip("companion.formation")
    table1 = formation.FormationParams.table1()
    pts = np.random.default_rng(1).normal(scale=10.0, size=(50, 2))
    center, heading = np.array([3.0, -2.0]), 0.7
    want = formation.weighted_radius(pts, center, heading, table1)
    got = metrics.weighted_radius(
        pts[:, None, :], center[None, :], np.array([heading]), np.array([table1.gamma])
    )[:, 0]
    np.testing.assert_allclose(got, want, rtol=1e-12)
