"""sitl.plots: the figures are inspected through their artists (axes labels, one line per
vehicle, band lines at the right levels), and the PNGs are written."""

from __future__ import annotations

import matplotlib
import numpy as np
import pytest
from synth_traces import Params, make_trace

from sitl import plots

P = Params()


def labels(ax):
    return [ln.get_label() for ln in ax.get_lines()]


def field_trace():
    return make_trace(
        n=3,
        duration=60.0,
        radius_fn=lambda k, t: 7.0 + np.sin(t / 5.0 + k),
        center_fn=lambda t: np.column_stack([t, 0.1 * t]),
    )


def convoy_trace():
    def truck(offset):
        return lambda t: np.column_stack([2.0 * t + offset, np.zeros(len(t))])

    tr = make_trace(
        n=12,
        duration=100.0,
        kind="heli",
        params=Params(r_star=30.0, gamma=2.0),
        center_fn=lambda t: np.column_stack([2.0 * t + 15.0, np.zeros(len(t))]),
        gamma_fn=lambda t: 2.0 - 0.8 * np.exp(-(((t - 50.0) / 10.0) ** 2)),
        convoy=[truck(0.0), truck(15.0), truck(30.0)],
        clearance=10.0,
    )
    tr.vehicles.pop(1)  # no alpha: the convoy lead broadcasts
    tr.road = np.array([[0.0, 0.0], [300.0, 0.0]])
    return tr


def test_figures_are_not_attached_to_a_gui():
    fig = plots.fig7_ellipse(field_trace())
    assert fig.canvas.manager is None  # built without pyplot: no window, no global state


def test_fig11_one_line_per_follower_and_dotted_black_uav_path():
    tr = field_trace()
    fig = plots.fig11_paths(tr)
    (ax,) = fig.axes
    names = labels(ax)
    assert names == ["UGV 10", "UGV 11", "UGV 12", "UAV 1 (alpha) path"]
    uav = ax.get_lines()[-1]
    assert uav.get_linestyle() == ":"
    assert matplotlib.colors.to_hex(uav.get_color()) == "#000000"
    assert ax.get_xlabel().startswith("east x [m]")
    assert ax.get_ylabel() == "north y [m]"
    assert ax.get_zlabel() == "time [s]"
    # time is the vertical axis: the z data of each line are the sample times
    x, y, z = ax.get_lines()[0].get_data_3d()
    np.testing.assert_allclose(z, tr.vehicles[10].times)
    assert ax.get_legend() is not None
    assert ax.get_title()


def test_fig11_relative_to_the_centre():
    tr = field_trace()
    ax = plots.fig11_paths(tr, relative=True).axes[0]
    x, y, _ = ax.get_lines()[-1].get_data_3d()  # the alpha sits on the centre
    assert np.abs(x).max() < 1e-9 and np.abs(y).max() < 1e-9
    assert "relative" in ax.get_xlabel()


def test_fig12_radius_lines_and_band():
    tr = field_trace()
    fig = plots.fig12_distance(tr, P)
    (ax,) = fig.axes
    lines = ax.get_lines()
    followers = [ln for ln in lines if ln.get_label().startswith("UGV")]
    assert len(followers) == 3
    assert all("r (eq 5)" in ln.get_label() for ln in followers)
    np.testing.assert_allclose(
        followers[1].get_ydata(), 7.0 + np.sin(tr.vehicles[11].times / 5.0 + 1), atol=1e-9
    )
    band = [ln for ln in lines if not ln.get_label().startswith("UGV")]
    levels = sorted(ln.get_ydata()[0] for ln in band)
    assert levels == pytest.approx([4.0, 7.0, 11.0])
    assert all(np.ptp(ln.get_ydata()) == 0 for ln in band)  # horizontal lines
    assert {ln.get_label() for ln in band} == {
        "inner edge R* - dR_in = 4 m",
        "ring R* = 7 m",
        "outer edge R* + dR_out = 11 m",
    }
    assert ax.get_xlabel() == "time [s]"
    assert "[m]" in ax.get_ylabel()


def test_fig12_optional_plain_distance_and_varying_r_star():
    tr = field_trace()
    tr.formation.r_star = np.linspace(7.0, 9.0, len(tr.formation.times))
    ax = plots.fig12_distance(tr, P, show_distance=True).axes[0]
    names = labels(ax)
    assert sum("distance to UAV" in n for n in names) == 3
    assert sum("r (eq 5)" in n for n in names) == 3
    ring = next(ln for ln in ax.get_lines() if ln.get_label() == "ring R*")
    assert ring.get_ydata()[0] == pytest.approx(7.0)
    assert ring.get_ydata()[-1] == pytest.approx(9.0)


def test_fig6_four_panels_with_road_convoy_followers_and_band():
    tr = convoy_trace()
    fig = plots.fig6_convoy_snapshots(tr, P)
    panels = [ax for ax in fig.axes if ax.get_visible()]
    assert len(panels) == 4
    times = plots.snapshot_times(tr)
    assert times == pytest.approx([100 / 300, 45.0, 75.0, 260 / 3])
    for ax, t in zip(panels, times, strict=True):
        assert ax.get_title() == f"t = {t:.0f} s"
        assert ax.get_xlabel() == "east x [m]" and ax.get_ylabel() == "north y [m]"
        lines = ax.get_lines()
        by_label = {ln.get_label(): ln for ln in lines}
        assert "road" in by_label
        convoy = by_label["convoy vehicles"]
        assert len(convoy.get_xdata()) == 3 and convoy.get_marker() == "o"
        followers = by_label["follower UAVs (12)"]
        assert len(followers.get_xdata()) == 12
        ellipses = [ln for ln in lines if ln.get_color() == "C3"]
        assert len(ellipses) == 3  # ring and both band edges
        # the ring R* is drawn where the followers are: every follower on it (eq 5)
        ring = by_label["ring R*"]
        x0 = 2.0 * t + 15.0
        assert np.min(ring.get_xdata()) == pytest.approx(x0 - 30.0, abs=0.05)
        assert np.max(ring.get_xdata()) == pytest.approx(x0 + 30.0, abs=0.05)
    assert panels[0].get_legend() is not None
    assert fig._suptitle.get_text()


def test_fig7_axes_ratio_and_heading():
    tr = convoy_trace()
    fig = plots.fig7_ellipse(tr)
    a_ax, ratio_ax, head_ax = fig.axes
    a, b = a_ax.get_lines()[:2]
    np.testing.assert_allclose(a.get_ydata(), 30.0)
    np.testing.assert_allclose(b.get_ydata(), 30.0 / tr.formation.gamma)
    ratio = ratio_ax.get_lines()[0]
    assert ratio.get_ydata().min() == pytest.approx(1.2, abs=1e-3)
    circle = ratio_ax.get_lines()[1]
    assert circle.get_label() == "circle (a = b)" and circle.get_ydata()[0] == 1.0
    assert head_ax.get_xlabel() == "time [s]"
    for ax in fig.axes:
        assert "[" in ax.get_ylabel()
        assert ax.get_legend() is not None


def test_uav_flight_panels():
    tr = field_trace()
    fig = plots.uav_flight(tr)
    ax_pw, ax_rpm, ax_alt, ax_err = fig.axes
    assert labels(ax_pw) == ["throttle (ch 8)", "collective"]
    assert ax_pw.get_ylabel() == "pulse width [µs]"
    assert labels(ax_rpm) == ["rotor speed"]
    assert labels(ax_alt) == ["altitude", "target altitude"]
    np.testing.assert_allclose(ax_err.get_lines()[0].get_ydata(), 0.3)
    assert ax_err.get_xlabel() == "time [s]"
    with pytest.raises(ValueError):
        plots.uav_flight(convoy_trace(), sysid=999)


def test_uav_flight_with_missing_extras_says_so():
    tr = field_trace()
    tr.vehicles[1].extra = {}
    fig = plots.uav_flight(tr, sysid=1)
    texts = [t.get_text() for ax in fig.axes for t in ax.texts]
    assert "pulse widths not recorded" in texts
    assert "rotor speed not recorded" in texts
    assert "hover target not recorded" in texts


def test_save_all_writes_non_empty_pngs(tmp_path):
    paths = plots.save_all(field_trace(), P, tmp_path / "field")
    assert [p.name for p in paths] == list(plots.FIGURE_FILES.values())
    for p in paths:
        data = p.read_bytes()
        assert data[:8] == b"\x89PNG\r\n\x1a\n" and len(data) > 10_000
    convoy = plots.save_all(convoy_trace(), P, tmp_path / "convoy", dpi=40)
    names = [p.name for p in convoy]
    assert "fig6_convoy_snapshots.png" in names
    assert "uav_flight.png" not in names  # no alpha, and no follower heli recorded a target
