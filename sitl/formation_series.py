"""The formation as a recorded run (:class:`sitl.trace.Trace`) gives it, on a common time grid.

The broadcast formation (centre, heading, ``R*``, ``gamma``, the band widths) interpolated onto
a grid of sample times (:func:`formation_at`), every vehicle's series resampled onto that grid
(:func:`resample`, NaN outside its own recorded span), the frame of the ring and the weighted
radius of eq 5 (:func:`formation_frame`, :func:`weighted_radius`), and the formation's true
centre (:func:`true_center`: the leader alpha's true position, or the enclosing-ellipse centre of
the convoy vehicles). Positions are ENU metres, headings rad CCW from east. :mod:`sitl.metrics`
judges the run on these; :mod:`sitl.plots` draws them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from sitl.trace import FormationTrace, Trace, VehicleTrace

__all__ = ["TIME_TOL_S", "WIDTHS", "BandView", "BandWidths", "FormationSeries", "band_widths",
           "convoy_center", "formation_at", "formation_frame", "leader_of", "resample",
           "span_mask", "time_grid", "true_center", "weighted_radius"]

#: tolerance on time comparisons (float sample stamps), seconds
TIME_TOL_S = 1e-6
#: the widths a formation carries, by field name
WIDTHS = ("dr_in", "dr_out", "dr_avoid")


@dataclass(frozen=True)
class BandWidths:
    """Band and avoidance widths (metres): one value each."""

    dr_in: float
    dr_out: float
    dr_avoid: float


@dataclass(frozen=True)
class FormationSeries:
    """The broadcast formation interpolated onto a time grid (see :func:`formation_at`)."""

    center: np.ndarray  # (T, 2)
    heading: np.ndarray  # (T,)
    r_star: np.ndarray  # (T,)
    gamma: np.ndarray  # (T,)
    valid: np.ndarray  # (T,) bool: inside the formation's recorded time span
    dr_in: np.ndarray | None = None  # (T,) the widths of the formation in use
    dr_out: np.ndarray | None = None
    dr_avoid: np.ndarray | None = None


@dataclass(frozen=True)
class BandView:
    """One view of the band on the grid: ``observed`` and ``in_band`` (N, T) bool, ``err`` the
    radial error ``r - R*`` (N, T, NaN where undefined) and ``occupancy`` (T,) the fraction of the
    observed followers in the band (NaN where none is observed)."""

    observed: np.ndarray
    in_band: np.ndarray
    err: np.ndarray
    occupancy: np.ndarray


def _recorded_widths(formation: FormationTrace, name: str) -> np.ndarray | None:
    """The recorded ``name`` width as an array (one value or one per sample), or None when the
    trace has none (None, empty or not finite anywhere)."""
    value = getattr(formation, name, None)
    if value is None:
        return None
    a = np.atleast_1d(np.asarray(value, dtype=float))
    return a if a.size and np.isfinite(a).any() else None


def band_widths(trace: Trace, params: Any = None) -> BandWidths:
    """The widths the followers steered by at the first recorded formation sample (from
    ``trace.formation``), each falling back to ``params``'s attribute (a FormationParams or any
    object with ``dr_in``, ``dr_out``, ``dr_avoid``) when the trace has none; NaN when neither."""

    def pick(name: str) -> float:
        recorded = _recorded_widths(trace.formation, name)
        if recorded is not None:
            return float(recorded[np.isfinite(recorded)][0])
        value = getattr(params, name, None) if params is not None else None
        return float("nan") if value is None else float(value)

    return BandWidths(*(pick(name) for name in WIDTHS))


def formation_at(
    formation: FormationTrace, times: np.ndarray, params: Any = None
) -> FormationSeries:
    """The broadcast formation at ``times``: linear interpolation between recorded samples (the
    heading unwrapped first), valid only inside ``[formation.times[0], formation.times[-1]]``.
    Per-sample widths are interpolated the same way; one recorded width (or ``params``'s, when
    the trace has none) holds for every sample."""
    times = np.asarray(times, dtype=float)
    ft = np.asarray(formation.times, dtype=float)
    nan = np.full(times.shape, np.nan)
    if ft.size == 0:
        return FormationSeries(
            np.full(times.shape + (2,), np.nan), nan, nan, nan, np.zeros(times.shape, bool),
            nan, nan, nan,
        )
    center = np.asarray(formation.center, dtype=float).reshape(-1, 2)
    heading = np.unwrap(np.asarray(formation.heading, dtype=float))
    cx = np.interp(times, ft, center[:, 0])
    cy = np.interp(times, ft, center[:, 1])
    hd = np.interp(times, ft, heading)
    rs = np.interp(times, ft, np.asarray(formation.r_star, dtype=float))
    gm = np.interp(times, ft, np.asarray(formation.gamma, dtype=float))
    widths = []
    for name in WIDTHS:
        recorded = _recorded_widths(formation, name)
        if recorded is not None and recorded.size == ft.size:
            widths.append(np.interp(times, ft, recorded))
        elif recorded is not None:
            widths.append(np.full(times.shape, float(recorded[np.isfinite(recorded)][0])))
        else:
            value = getattr(params, name, None) if params is not None else None
            widths.append(nan if value is None else np.full(times.shape, float(value)))
    tol = 1e-9
    valid = (times >= ft[0] - tol) & (times <= ft[-1] + tol)
    return FormationSeries(np.stack([cx, cy], axis=-1), hd, rs, gm, valid, *widths)


def formation_frame(
    xy: np.ndarray, center: np.ndarray, heading: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Eq 3: ``(x_r, y_r) = R(-phi)(p - c)``; ``xy`` (..., T, 2) against per-sample centre (T, 2)
    and heading (T,)."""
    dx = xy[..., 0] - center[:, 0]
    dy = xy[..., 1] - center[:, 1]
    c, s = np.cos(heading), np.sin(heading)
    return c * dx + s * dy, -s * dx + c * dy


def weighted_radius(
    xy: np.ndarray, center: np.ndarray, heading: np.ndarray, gamma: np.ndarray
) -> np.ndarray:
    """Eq 5: ``r = sqrt(x_r^2 + gamma^2 y_r^2)`` per sample, shapes as :func:`formation_frame`."""
    xr, yr = formation_frame(xy, center, heading)
    return np.hypot(xr, gamma * yr)


def convoy_center(points: np.ndarray, heading: np.ndarray) -> np.ndarray:
    """The centre rule of ``companion.formation.enclosing_ellipse``, per sample: the midpoint of
    the points' bounding box in the frame of ``heading`` (eq 3 about the origin), turned back to
    the world. ``points`` (K, T, 2) world metres (NaN: absent at that sample), ``heading`` (T,)
    rad; returns (T, 2), NaN where no point is present."""
    c, s = np.cos(heading), np.sin(heading)
    xr = c * points[..., 0] + s * points[..., 1]
    yr = -s * points[..., 0] + c * points[..., 1]
    present = np.isfinite(xr) & np.isfinite(yr)
    some = present.any(axis=0)
    with np.errstate(invalid="ignore"):  # no point present: inf - inf, NaN as wanted
        mx = 0.5 * (np.where(present, xr, np.inf).min(0) + np.where(present, xr, -np.inf).max(0))
        my = 0.5 * (np.where(present, yr, np.inf).min(0) + np.where(present, yr, -np.inf).max(0))
    out = np.stack([c * mx - s * my, s * mx + c * my], axis=-1)
    out[~some] = np.nan
    return out


def time_grid(vehicles: list[VehicleTrace]) -> np.ndarray:
    """The union of the vehicles' sample times, sorted."""
    if not vehicles:
        return np.zeros(0)
    return np.unique(np.concatenate([np.asarray(v.times, dtype=float) for v in vehicles]))


def span_mask(vehicle: VehicleTrace, times: np.ndarray) -> np.ndarray:
    """``times`` inside the vehicle's own recorded span ``[first, last]`` sample time."""
    vt = np.asarray(vehicle.times, dtype=float)
    if len(vt) == 0:
        return np.zeros(len(times), bool)
    return (times >= vt[0]) & (times <= vt[-1])


def resample(vehicle: VehicleTrace, times: np.ndarray, values: np.ndarray | None = None):
    """``values`` (default the position, (T_v, D)) linearly interpolated onto ``times``; NaN
    outside the vehicle's own recorded span."""
    vt = np.asarray(vehicle.times, dtype=float)
    src = np.asarray(vehicle.position if values is None else values, dtype=float)
    flat = src.reshape(len(vt), -1)
    out = np.full((len(times), flat.shape[1]), np.nan)
    if len(vt) == 0:
        return out.reshape((len(times),) + src.shape[1:])
    if len(vt) == len(times) and np.array_equal(vt, times):
        return src.copy()
    inside = span_mask(vehicle, times)
    for k in range(flat.shape[1]):
        out[inside, k] = np.interp(times[inside], vt, flat[:, k])
    return out.reshape((len(times),) + src.shape[1:])


def leader_of(trace: Trace) -> VehicleTrace | None:
    """The formation's leader: the alpha with the lowest system id, else the convoy lead
    (the convoy vehicle with the lowest id); None without either."""
    for role in ("alpha", "convoy"):
        found = sorted(
            (v for v in trace.vehicles.values() if v.role == role), key=lambda v: v.sysid
        )
        if found:
            return found[0]
    return None


def true_center(
    trace: Trace, grid: np.ndarray, fs: FormationSeries
) -> tuple[np.ndarray, str]:
    """The formation's true centre on ``grid`` and where it comes from: the leader alpha's true
    position (``"alpha"``); with a convoy leader, :func:`convoy_center` of every convoy vehicle's
    true position with the broadcast heading (``"convoy"``); with no leader, the broadcast centre
    (``"broadcast"``). NaN where the source has no sample."""
    leader = leader_of(trace)
    if leader is None:
        return fs.center.copy(), "broadcast"
    if leader.role == "alpha":
        return resample(leader, grid)[:, :2], "alpha"
    convoy = [v for v in trace.vehicles.values() if v.role == "convoy"]
    pts = np.stack([resample(v, grid)[:, :2] for v in convoy])
    return convoy_center(pts, fs.heading), "convoy"
