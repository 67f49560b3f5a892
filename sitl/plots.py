"""Figures of a recorded run, after the paper's Figs. 6, 7, 11 and 12, plus the UAV's flight.

Each ``fig*`` function returns a :class:`matplotlib.figure.Figure` built without pyplot (no
display, no global state; PNGs are rendered by Agg), titled and labelled to be read without the
paper. :func:`save_all` writes every figure that applies to the run and returns the paths.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from sitl.formation_series import band_widths, formation_at, resample, weighted_radius
from sitl.trace import Trace, VehicleTrace

# Fig. 6 of the paper shows t = 1, 135, 225 and 260 s of a 300 s run.
PAPER_SNAPSHOT_FRACTIONS = (1 / 300, 135 / 300, 225 / 300, 260 / 300)
_LEGEND_MAX = 12
DPI = 120


def vehicle_label(v: VehicleTrace) -> str:
    """``UAV 12`` / ``UGV 3`` / ``convoy 100``: how a vehicle is named in legends."""
    if v.role == "convoy":
        return f"convoy {v.sysid}"
    return f"{'UAV' if v.kind in ('heli', 'copter') else 'UGV'} {v.sysid}"


def _followers(trace: Trace) -> list[VehicleTrace]:
    return sorted(trace.followers(), key=lambda v: v.sysid)


def _by_role(trace: Trace, role: str) -> list[VehicleTrace]:
    return sorted((v for v in trace.vehicles.values() if v.role == role), key=lambda v: v.sysid)


def _legend(ax: Axes, count: int, **kw: Any) -> None:
    if count <= _LEGEND_MAX:
        ax.legend(fontsize="small", **kw)


def fig11_paths(trace: Trace, relative: bool = False) -> Figure:
    """Fig. 11: every follower's path in 3-D with time on the vertical axis, one solid line per
    follower, the alpha's (UAV's) path dotted black, convoy vehicles solid black. ``relative``
    plots positions relative to the broadcast formation centre instead of the field frame."""
    fig = Figure(figsize=(8, 7))
    ax = fig.add_subplot(projection="3d")

    def xy_of(v: VehicleTrace) -> np.ndarray:
        xy = np.asarray(v.position, dtype=float)[:, :2]
        if relative:
            xy = xy - formation_at(trace.formation, np.asarray(v.times, float)).center
        return xy

    followers = _followers(trace)
    for v in followers:
        xy = xy_of(v)
        ax.plot(xy[:, 0], xy[:, 1], v.times, lw=1.2, label=vehicle_label(v))
    for v in _by_role(trace, "alpha"):
        xy = xy_of(v)
        ax.plot(xy[:, 0], xy[:, 1], v.times, "k:", lw=1.8, label=f"{vehicle_label(v)} (alpha) path")
    for v in _by_role(trace, "convoy"):
        xy = xy_of(v)
        ax.plot(xy[:, 0], xy[:, 1], v.times, "k-", lw=1.0, label=f"{vehicle_label(v)} path")
    frame = "relative to the formation centre" if relative else "field frame"
    ax.set_xlabel(f"east x [m] ({frame})")
    ax.set_ylabel("north y [m]")
    ax.set_zlabel("time [s]")
    ax.set_title("Robot paths over time (Fig. 11): time runs upward")
    _legend(ax, len(ax.lines), loc="upper left")
    return fig


def _band_lines(ax: Axes, times: np.ndarray, r_star: np.ndarray, dr_in: float, dr_out: float):
    """R* - dR_in, R*, R* + dR_out: horizontal lines when R* is constant, else series."""
    styles = (
        (-dr_in, "--", "inner edge R* - dR_in"),
        (0.0, "-", "ring R*"),
        (dr_out, "--", "outer edge R* + dR_out"),
    )
    constant = r_star.size and np.nanmax(r_star) - np.nanmin(r_star) < 1e-9
    for offset, ls, name in styles:
        if constant:
            level = float(r_star[0]) + offset
            ax.axhline(level, color="0.3", ls=ls, lw=1.0, label=f"{name} = {level:g} m")
        else:
            ax.plot(times, r_star + offset, color="0.3", ls=ls, lw=1.0, label=name)


def fig12_distance(trace: Trace, params: Any = None, show_distance: bool = False) -> Figure:
    """Fig. 12: each follower's weighted radius ``r`` (eq 5) from the broadcast formation centre
    over time, with the band ``R* - dR_in``, ``R*``, ``R* + dR_out`` drawn. Like the band
    metrics (docs/metrics.md) it uses the follower's own position estimate when the trace has
    one (``extra["estimate"]``), as the paper's Fig. 12 uses the robots' GPS. With ``gamma != 1``
    the band is an ellipse, so the paper's plain distance does not have fixed band edges; it can
    be added (dashed, thin) with ``show_distance``: the horizontal distance to the alpha, or to
    the formation centre when there is no alpha."""
    fig = Figure(figsize=(10, 5.5))
    ax = fig.add_subplot()
    bw = band_widths(trace, params)
    alphas = _by_role(trace, "alpha")
    followers = _followers(trace)
    for k, v in enumerate(followers):
        t = np.asarray(v.times, dtype=float)
        fs = formation_at(trace.formation, t)
        xy = np.asarray(v.extra.get("estimate", v.position), dtype=float)[:, :2]
        r = weighted_radius(xy, fs.center, fs.heading, fs.gamma)
        r[~fs.valid] = np.nan
        color = f"C{k % 10}"
        ax.plot(t, r, color=color, lw=1.2, label=f"{vehicle_label(v)}: r (eq 5)")
        if show_distance:
            ref = resample(alphas[0], t)[:, :2] if alphas else fs.center
            d = np.hypot(*(xy - ref).T)
            who = "UAV" if alphas else "centre"
            name = f"{vehicle_label(v)}: distance to {who}"
            ax.plot(t, d, color=color, lw=0.7, ls=":", label=name)
    ft = np.asarray(trace.formation.times, dtype=float)
    _band_lines(ax, ft, np.asarray(trace.formation.r_star, dtype=float), bw.dr_in, bw.dr_out)
    ax.set_xlabel("time [s]")
    ax.set_ylabel("weighted radius r = sqrt(x_r² + γ² y_r²) [m]")
    ax.set_title("Followers' distance from the formation centre (Fig. 12), band drawn")
    ax.grid(True, alpha=0.3)
    _legend(ax, len(ax.lines), loc="upper right")
    return fig


def ellipse_points(center, heading: float, r: float, gamma: float, n: int = 181) -> np.ndarray:
    """World points of the ring ``r = const`` (eq 5): semi-axes ``r`` along the heading and
    ``r / gamma`` across it. Returns (n, 2)."""
    th = np.linspace(0.0, 2 * np.pi, n)
    xr, yr = r * np.cos(th), r * np.sin(th) / gamma
    c, s = np.cos(heading), np.sin(heading)
    return np.column_stack([center[0] + c * xr - s * yr, center[1] + s * xr + c * yr])


def snapshot_times(trace: Trace, fractions: Sequence[float] = PAPER_SNAPSHOT_FRACTIONS):
    """Instants at the paper's fractions of the run (t = 1, 135, 225, 260 of 300 s)."""
    ft = np.asarray(trace.formation.times, dtype=float)
    t0, t1 = (float(ft[0]), float(ft[-1])) if ft.size else (0.0, 0.0)
    return [t0 + f * (t1 - t0) for f in fractions]


def _position_at(v: VehicleTrace, t: float) -> np.ndarray:
    vt = np.asarray(v.times, dtype=float)
    if not len(vt) or t < vt[0] or t > vt[-1]:
        return np.full(2, np.nan)
    pos = np.asarray(v.position, dtype=float)
    return np.array([np.interp(t, vt, pos[:, 0]), np.interp(t, vt, pos[:, 1])])


def fig6_convoy_snapshots(
    trace: Trace, params: Any = None, times: Sequence[float] | None = None
) -> Figure:
    """Fig. 6: four panels at four instants (default :func:`snapshot_times`): the road polyline,
    the convoy vehicles (dark circles), the followers, the alpha, the broadcast ring ``R*``
    (solid) and the band edges ``R* - dR_in``, ``R* + dR_out`` (dashed)."""
    times = list(times) if times is not None else snapshot_times(trace)
    bw = band_widths(trace, params)
    fig = Figure(figsize=(11, 10))
    axes = fig.subplots(2, 2).ravel()
    followers = _followers(trace)
    convoy = _by_role(trace, "convoy")
    alphas = _by_role(trace, "alpha")
    for ax, t in zip(axes, times, strict=False):
        fs = formation_at(trace.formation, np.array([t]))
        c, h, rs, g = fs.center[0], fs.heading[0], fs.r_star[0], fs.gamma[0]
        if trace.road is not None and len(trace.road):
            road = np.asarray(trace.road, dtype=float)
            ax.plot(road[:, 0], road[:, 1], color="0.6", lw=3, label="road")
        if fs.valid[0]:
            for r, ls, name in (
                (rs - bw.dr_in, "--", "band edges"),
                (rs, "-", "ring R*"),
                (rs + bw.dr_out, "--", None),
            ):
                if r > 0:
                    pts = ellipse_points(c, h, r, g)
                    ax.plot(pts[:, 0], pts[:, 1], color="C3", ls=ls, lw=1.0, label=name)
        if convoy:
            cp = np.array([_position_at(v, t) for v in convoy])
            ax.plot(cp[:, 0], cp[:, 1], "o", color="0.1", ms=9, ls="none", label="convoy vehicles")
        if alphas:
            ap = np.array([_position_at(v, t) for v in alphas])
            ax.plot(ap[:, 0], ap[:, 1], "k*", ms=12, ls="none", label="alpha (UAV)")
        if followers:
            fp = np.array([_position_at(v, t) for v in followers])
            kind = "UAV" if followers[0].kind in ("heli", "copter") else "UGV"
            ax.plot(
                fp[:, 0],
                fp[:, 1],
                "^" if kind == "UAV" else "s",
                color="C0",
                ms=5,
                ls="none",
                label=f"follower {kind}s ({len(followers)})",
            )
        if fs.valid[0]:
            half = 1.5 * (rs + bw.dr_out) * max(1.0, 1.0 / g)
            ax.set_xlim(c[0] - half, c[0] + half)
            ax.set_ylim(c[1] - half, c[1] + half)
        ax.set_aspect("equal", adjustable="box")
        ax.set_title(f"t = {t:.0f} s")
        ax.set_xlabel("east x [m]")
        ax.set_ylabel("north y [m]")
        ax.grid(True, alpha=0.3)
    axes[0].legend(fontsize="small", loc="upper left")
    for ax in axes[len(times) :]:
        ax.set_visible(False)
    fig.suptitle("Swarm around the formation at four instants (Fig. 6)")
    fig.tight_layout()
    return fig


def fig7_ellipse(trace: Trace) -> Figure:
    """Fig. 7: the broadcast ellipse over time: semi-axes ``a = R*`` (along the heading) and
    ``b = R*/gamma``, the axis ratio ``a/b = gamma`` (1 = circle) and the heading."""
    f = trace.formation
    t = np.asarray(f.times, dtype=float)
    a = np.asarray(f.r_star, dtype=float)
    gamma = np.asarray(f.gamma, dtype=float)
    b = a / gamma
    fig = Figure(figsize=(9, 8))
    ax1, ax2, ax3 = fig.subplots(3, 1, sharex=True)
    ax1.plot(t, a, label="a = R* (along the heading)")
    ax1.plot(t, b, label="b = R*/γ (across)")
    ax1.set_ylabel("semi-axis [m]")
    ax1.legend(fontsize="small")
    ax2.plot(t, gamma, color="C2", label="a/b = γ")
    ax2.axhline(1.0, color="0.5", ls=":", lw=1.0, label="circle (a = b)")
    ax2.set_ylabel("axis ratio a/b [-]")
    ax2.legend(fontsize="small")
    ax3.plot(
        t, np.degrees(np.unwrap(np.asarray(f.heading, dtype=float))), color="C4", label="heading φ"
    )
    ax3.set_ylabel("heading φ [deg, CCW from east]")
    ax3.set_xlabel("time [s]")
    ax3.legend(fontsize="small")
    for ax in (ax1, ax2, ax3):
        ax.grid(True, alpha=0.3)
    fig.suptitle("Formation ellipse parameters over time (Fig. 7)")
    fig.tight_layout()
    return fig


def flight_vehicle(trace: Trace, sysid: int | None = None) -> VehicleTrace | None:
    """The heli :func:`uav_flight` shows: ``sysid``, else the alpha heli, else the first heli
    with a recorded hover target."""
    if sysid is not None:
        return trace.vehicles.get(sysid)
    helis = sorted((v for v in trace.vehicles.values() if v.kind == "heli"), key=lambda v: v.sysid)
    for v in helis:
        if v.role == "alpha":
            return v
    for v in helis:
        if "target" in v.extra:
            return v
    return None


def uav_flight(trace: Trace, sysid: int | None = None) -> Figure:
    """The UAV's flight, stacked over time: throttle (and collective) pulse widths, rotor speed,
    altitude against the hover target, and horizontal distance from the hover target."""
    v = flight_vehicle(trace, sysid)
    if v is None:
        raise ValueError("no helicopter in the trace")
    t = np.asarray(v.times, dtype=float)
    pos = np.asarray(v.position, dtype=float)
    target = v.extra.get("target")
    fig = Figure(figsize=(9, 10))
    axes = fig.subplots(4, 1, sharex=True)

    def missing(ax: Axes, what: str) -> None:
        ax.text(0.5, 0.5, f"{what} not recorded", ha="center", va="center", transform=ax.transAxes)

    ax = axes[0]
    if "throttle_us" in v.extra:
        ax.plot(t, v.extra["throttle_us"], label="throttle (ch 8)")
    if "collective_us" in v.extra:
        ax.plot(t, v.extra["collective_us"], label="collective")
    if ax.lines:
        ax.legend(fontsize="small")
    else:
        missing(ax, "pulse widths")
    ax.set_ylabel("pulse width [µs]")
    ax = axes[1]
    if "rotor_rpm" in v.extra:
        ax.plot(t, v.extra["rotor_rpm"], color="C1", label="rotor speed")
        ax.legend(fontsize="small")
    else:
        missing(ax, "rotor speed")
    ax.set_ylabel("rotor speed [rpm]")
    ax = axes[2]
    ax.plot(t, pos[:, 2], color="C2", label="altitude")
    if target is not None:
        ax.plot(t, np.asarray(target, dtype=float)[:, 2], "k--", lw=1.0, label="target altitude")
    ax.set_ylabel("altitude (up) [m]")
    ax.legend(fontsize="small")
    ax = axes[3]
    if target is not None:
        e = pos[:, :2] - np.asarray(target, dtype=float)[:, :2]
        ax.plot(t, np.hypot(e[:, 0], e[:, 1]), color="C3", label="horizontal error")
        ax.legend(fontsize="small")
    else:
        missing(ax, "hover target")
    ax.set_ylabel("horizontal error [m]")
    ax.set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
    fig.suptitle(f"{vehicle_label(v)} flight: throttle, rotor speed, altitude, position error")
    fig.tight_layout()
    return fig


FIGURE_FILES = {
    "fig11_paths": "fig11_paths.png",
    "fig12_distance": "fig12_distance.png",
    "fig6_convoy_snapshots": "fig6_convoy_snapshots.png",
    "fig7_ellipse": "fig7_ellipse.png",
    "uav_flight": "uav_flight.png",
}


def save_figure(fig: Figure, path: str | Path, dpi: int = DPI) -> Path:
    """Render ``fig`` to a PNG at ``path``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=dpi)
    return path


def save_all(trace: Trace, params: Any, out_dir: str | Path, dpi: int = DPI) -> list[Path]:
    """Write every figure that applies to the run into ``out_dir`` (names in
    :data:`FIGURE_FILES`): the follower figures when there are followers, Figs. 6 and 7 when a
    formation was broadcast, the flight when there is a helicopter to show."""
    out = Path(out_dir)
    written = []
    has_followers = bool(trace.followers())
    has_formation = len(trace.formation.times) > 0
    jobs = []
    if has_followers:
        jobs.append(("fig11_paths", lambda: fig11_paths(trace)))
        jobs.append(("fig12_distance", lambda: fig12_distance(trace, params)))
    if has_formation:
        jobs.append(("fig6_convoy_snapshots", lambda: fig6_convoy_snapshots(trace, params)))
        jobs.append(("fig7_ellipse", lambda: fig7_ellipse(trace)))
    if flight_vehicle(trace) is not None:
        jobs.append(("uav_flight", lambda: uav_flight(trace)))
    for name, make in jobs:
        written.append(save_figure(make(), out / FIGURE_FILES[name], dpi))
    return written
