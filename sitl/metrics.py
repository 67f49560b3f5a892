"""Formation metrics computed from a recorded run (:class:`sitl.trace.Trace`).

Every metric is defined in ``docs/metrics.md``; the names there are the keys here. The result of
:func:`compute` is plain JSON-ready data (floats, ints, bools, lists, ``None`` for undefined), so
it goes into ``report.json`` as it is.

The band is judged twice. On the *truth* (the keys without a suffix, which the scenarios'
expectations read): each follower's true position against the true centre of the formation (the
leader alpha's true position, or the enclosing-ellipse centre of the convoy vehicles' true
positions) with the heading, ``R*``, ``gamma`` and band widths the leader broadcast. On the
followers' *estimate* (the ``*_estimate`` keys, the paper's Fig. 12): each follower's own position
estimate against the broadcast centre. A follower sample without a valid position estimate is
out of the band in both views: the follower is observed and not holding its place.

All follower series are put on one time grid (the union of the followers' sample times; the world
records every vehicle on the same ticks, so this is normally exactly those ticks) and the broadcast
formation is interpolated onto it (:mod:`sitl.formation_series`, whose names are importable
from here too). Everything is vectorised over followers and samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from sitl.formation_series import (
    TIME_TOL_S,
    WIDTHS,
    BandView,
    BandWidths,
    FormationSeries,
    band_widths,
    convoy_center,
    formation_at,
    formation_frame,
    leader_of,
    resample,
    span_mask,
    time_grid,
    true_center,
    weighted_radius,
)
from sitl.trace import FormationTrace, Trace, VehicleTrace

__all__ = ["BandView", "BandWidths", "FormationSeries", "band_metrics", "band_widths",
           "compute", "convergence_time", "convoy_center", "ellipse_metrics", "formation_at",
           "formation_frame", "landing_metrics", "leader_metrics", "radio_metrics", "resample",
           "span_mask", "split", "time_grid", "true_center", "weighted_radius"]

#: per-sample occupancy at or above this holds the band
OCCUPANCY_THRESHOLD = 0.9
#: a dip (a run of samples below the threshold) lasts at most this long, seconds
MAX_DIP_S = 2.0
#: the dips after the convergence time total at most this fraction of the rest of the run
MAX_DIP_FRACTION = 0.05
#: a convergence time in this last fraction of the run is no convergence
LATE_FRACTION = 0.10
#: ``band_occupancy_whole_run`` leaves out the run's first seconds (the gathering)
SETTLE_S = 60.0
EDGE_WINDOW_S = 10.0
_ARC_TABLE = 360
_PAIR_CHUNK = 512


def convergence_time(
    times: np.ndarray,
    occupancy: np.ndarray,
    threshold: float = OCCUPANCY_THRESHOLD,
    max_dip_s: float = MAX_DIP_S,
    max_dip_fraction: float = MAX_DIP_FRACTION,
    late_fraction: float = LATE_FRACTION,
) -> float | None:
    """The earliest time ``t_c`` after which the fleet holds the band, or ``None``.

    A sample is good when ``occupancy >= threshold``; NaN samples (nothing observed) are skipped.
    ``t_c`` is a good sample's time (the first sample, or the first good one after a run of bad
    ones) such that every run of bad samples after it is a *dip* of at most ``max_dip_s`` (from
    its first bad sample to the first good one after it), the dips after ``t_c`` total at most
    ``max_dip_fraction`` of the rest of the run ``times[-1] - t_c``, and ``t_c`` lies before the
    last ``late_fraction`` of the run ``[times[0], times[-1]]``. Time comparisons allow
    :data:`TIME_TOL_S`. A run that ends on a bad sample has not converged.
    """
    times = np.asarray(times, dtype=float)
    if times.size == 0:
        return None
    keep = np.isfinite(occupancy)
    t = times[keep]
    occ = np.asarray(occupancy, dtype=float)[keep]
    if t.size == 0:
        return None
    run_start, run_end = float(times[0]), float(times[-1])
    late = run_start + (1.0 - late_fraction) * (run_end - run_start)
    bad = occ < threshold
    if bad[-1]:
        return None
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)  # index of the first good sample after each run
    dips = t[ends] - t[starts]
    # candidate k is the first sample (k = 0, when good) or the end of run k - 1; the runs after
    # it are runs k, k + 1, ...
    cand = np.concatenate([[0] if not bad[0] else [], ends]).astype(int)
    first_after = np.arange(len(ends) + 1) if not bad[0] else np.arange(1, len(ends) + 1)
    long = np.flatnonzero(dips > max_dip_s + TIME_TOL_S)
    later_total = np.concatenate([np.cumsum(dips[::-1])[::-1], [0.0]])  # dips from run j on
    tc = t[cand]
    ok = first_after > (long[-1] if long.size else -1)
    ok &= later_total[first_after] <= max_dip_fraction * (run_end - tc) + TIME_TOL_S
    ok &= tc < late - TIME_TOL_S
    hit = np.flatnonzero(ok)
    return float(tc[hit[0]]) if hit.size else None


def _f(x: Any) -> float | None:
    """A JSON-ready float: ``None`` for NaN, inf or None."""
    if x is None:
        return None
    x = float(x)
    return x if np.isfinite(x) else None


def _nanmean(a: np.ndarray) -> float | None:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(a.mean()) if a.size else None


def _rms(a: np.ndarray) -> float | None:
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    return float(np.sqrt(np.mean(a * a))) if a.size else None


def _arc_position(theta: np.ndarray, gamma: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Arc length from the +x vertex of the ellipse ``(cos t, sin t / gamma)`` to eccentric
    anomaly ``theta`` (N, T), and the perimeter (T,), by a per-sample trapezoid table."""
    grid = np.linspace(0.0, 2 * np.pi, _ARC_TABLE + 1)
    g = gamma[:, None]
    speed = np.sqrt(np.sin(grid) ** 2 + (np.cos(grid) / g) ** 2)  # (T, M+1)
    step = grid[1] - grid[0]
    cum = np.concatenate(
        [np.zeros((len(gamma), 1)), np.cumsum(0.5 * (speed[:, 1:] + speed[:, :-1]) * step, 1)], 1
    )
    th = np.mod(theta, 2 * np.pi)
    pos = th / step
    k = np.clip(np.floor(np.nan_to_num(pos)).astype(int), 0, _ARC_TABLE - 1)
    frac = pos - k
    rows = np.broadcast_to(np.arange(len(gamma)), theta.shape)
    s = cum[rows, k] + frac * (cum[rows, k + 1] - cum[rows, k])
    s[~np.isfinite(theta)] = np.nan
    return s, cum[:, -1]


def spacing_cv(
    xy: np.ndarray, center: np.ndarray, heading: np.ndarray, gamma: np.ndarray
) -> np.ndarray:
    """Per sample, std/mean of the gaps between neighbouring followers along the ring (arc length
    of the ellipse ``r = R*`` between their eccentric anomalies, including the wrap-around gap).
    ``xy`` (N, T, 2) against ``center`` (T, 2), ``heading`` and ``gamma`` (T,); NaN where fewer
    than two followers are present."""
    n, t = xy.shape[:2]
    out = np.full(t, np.nan)
    if n < 2 or t == 0:
        return out
    xr, yr = formation_frame(xy, center, heading)
    theta = np.arctan2(gamma * yr, xr)
    gam = np.where(np.isfinite(gamma) & (gamma > 0), gamma, 1.0)
    s, perimeter = _arc_position(theta, gam)
    s = np.sort(s.T, axis=1)  # (T, N), NaN last
    count = np.isfinite(s).sum(axis=1)
    ok = count >= 2
    if not ok.any():
        return out
    s, count, perimeter = s[ok], count[ok], perimeter[ok]
    inner = np.diff(s, axis=1)
    last = s[np.arange(len(s)), count - 1]
    wrap = perimeter - last + s[:, 0]
    gaps = np.concatenate([inner, wrap[:, None]], axis=1)
    mean = np.nanmean(gaps, axis=1)
    out[np.flatnonzero(ok)] = np.nanstd(gaps, axis=1) / mean
    return out


def judge_band(
    xy: np.ndarray,
    fix: np.ndarray,
    observed: np.ndarray,
    center: np.ndarray,
    fs: FormationSeries,
) -> BandView:
    """The band (eq 6 on eq 5's radius, both edges inclusive) for positions ``xy`` (N, T, 2)
    against ``center`` (T, 2) with the broadcast heading, ``R*``, ``gamma`` and widths of ``fs``.
    ``observed`` (N, T) says which samples count; of those, one without a valid position
    estimate (``fix`` false) is out of the band."""
    r = weighted_radius(xy, center, fs.heading, fs.gamma)
    err = r - fs.r_star
    err = np.where(observed, err, np.nan)
    with np.errstate(invalid="ignore"):
        inside = (err >= -fs.dr_in) & (err <= fs.dr_out)
    in_band = observed & fix & inside
    count = observed.sum(axis=0)
    occ = np.where(count > 0, in_band.sum(axis=0) / np.maximum(count, 1), np.nan)
    return BandView(observed, in_band, err, occ)


def first_reached(times: np.ndarray, occupancy: np.ndarray, threshold: float) -> float | None:
    """The first time at which the per-sample occupancy is at least ``threshold``."""
    with np.errstate(invalid="ignore"):
        hit = np.flatnonzero(occupancy >= threshold)
    return float(times[hit[0]]) if hit.size else None


def band_metrics(
    grid: np.ndarray,
    view: BandView,
    threshold: float,
    max_dip_s: float,
    suffix: str = "",
) -> tuple[dict[str, Any], np.ndarray]:
    """The swarm's band keys of one view (``suffix`` ``""`` for the truth, ``"_estimate"``) and
    its after-convergence mask (every sample when it has not converged)."""
    tc = convergence_time(grid, view.occupancy, threshold, max_dip_s) if len(grid) else None
    after = grid >= tc if tc is not None else np.ones(len(grid), bool)
    settled = grid >= grid[0] + SETTLE_S - TIME_TOL_S if len(grid) else after
    obs, inb, err = view.observed, view.in_band, view.err
    n_after = int(obs[:, after].sum())
    n_settled = int(obs[:, settled].sum())
    out = {
        "converged": tc is not None,
        "convergence_time_s": _f(tc),
        "band_reached_time_s": first_reached(grid, view.occupancy, threshold),
        "band_samples": n_after,
        "band_occupancy": _f(inb[:, after].sum() / n_after) if n_after else None,
        "band_occupancy_whole_run": _f(inb[:, settled].sum() / n_settled) if n_settled else None,
        "band_occupancy_all": _f(inb.sum() / obs.sum()) if obs.any() else None,
        "rms_radial_error_m": _rms(err[:, after]),
        "max_radial_error_m": _f(np.nanmax(np.abs(err[:, after])))
        if np.isfinite(err[:, after]).any()
        else None,
    }
    return {k + suffix: v for k, v in out.items()}, after


def _pair_distances(xy: np.ndarray, window: np.ndarray, dr_avoid: np.ndarray):
    """Horizontal pairwise distances of followers ``xy`` (N, T, 2), chunked over time.

    Returns (per-pair min over all samples (P,), per-pair min over ``window`` (P,), all distances
    in ``window`` (finite, flattened), the minimum of distance / ``dr_avoid`` (per sample) in
    ``window``, pair index arrays)."""
    n, t = xy.shape[:2]
    i, j = np.triu_indices(n, 1)
    min_all = np.full(len(i), np.inf)
    min_win = np.full(len(i), np.inf)
    min_ratio = np.inf
    collected = []
    for a in range(0, t, _PAIR_CHUNK):
        b = min(t, a + _PAIR_CHUNK)
        d = xy[i, a:b] - xy[j, a:b]
        dist = np.hypot(d[..., 0], d[..., 1])  # (P, chunk)
        masked = np.where(np.isfinite(dist), dist, np.inf)
        min_all = np.minimum(min_all, masked.min(axis=1, initial=np.inf))
        sel = window[a:b]
        if sel.any():
            part = masked[:, sel]
            min_win = np.minimum(min_win, part.min(axis=1, initial=np.inf))
            collected.append(part[np.isfinite(part)])
            with np.errstate(invalid="ignore", divide="ignore"):
                ratio = part / dr_avoid[a:b][sel]
            ratio = ratio[np.isfinite(ratio)]
            if ratio.size:
                min_ratio = min(min_ratio, float(ratio.min()))
    flat = np.concatenate(collected) if collected else np.zeros(0)
    return min_all, min_win, flat, min_ratio, i, j


def _per_vehicle_min(pair_min: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.inf)
    np.minimum.at(out, i, pair_min)
    np.minimum.at(out, j, pair_min)
    return out


#: how high above its first recorded position (m, true) a helicopter counts as airborne
AIRBORNE_M = 1.0


def landing_metrics(vehicle: VehicleTrace) -> dict[str, Any]:
    """Whether a helicopter landed, on truth: ``landed`` is true when it was airborne (more
    than :data:`AIRBORNE_M` above its first recorded position) and ends the run on the ground,
    not crashed; ``touchdown_time_s`` is the first sample on the ground after its last airborne
    one (None when it did not land)."""
    pos = np.asarray(vehicle.position, dtype=float)
    if not len(pos):
        return {"landed": False, "touchdown_time_s": None}
    airborne = pos[:, 2] - pos[0, 2] > AIRBORNE_M
    crashed = vehicle.extra.get("crashed")
    wrecked = bool(np.asarray(crashed, dtype=bool).any()) if crashed is not None else False
    landed = bool(airborne.any() and not airborne[-1] and not wrecked)
    last = int(np.flatnonzero(airborne)[-1]) + 1 if landed else None
    times = np.asarray(vehicle.times, dtype=float)
    return {"landed": landed, "touchdown_time_s": _f(times[last]) if last is not None else None}


def leader_metrics(vehicle: VehicleTrace, waypoints: np.ndarray | None) -> dict[str, Any]:
    """Hover/track error against ``extra["target"]``, distance to each waypoint and, for a
    helicopter, :func:`landing_metrics`."""
    out: dict[str, Any] = {}
    if vehicle.kind == "heli":
        out.update(landing_metrics(vehicle))
    pos = np.asarray(vehicle.position, dtype=float)
    target = vehicle.extra.get("target")
    if target is not None:
        err = pos - np.asarray(target, dtype=float)
        ok = np.isfinite(err).all(axis=1)
        h = np.hypot(err[ok, 0], err[ok, 1])
        v = err[ok, 2]
        out["hover_rms_horizontal_m"] = _rms(h)
        out["hover_rms_vertical_m"] = _rms(v)
        out["hover_max_horizontal_m"] = _f(h.max()) if h.size else None
        out["hover_max_vertical_m"] = _f(np.abs(v).max()) if v.size else None
    if waypoints is not None and len(waypoints):
        wp = np.asarray(waypoints, dtype=float).reshape(-1, 3)
        ok = np.isfinite(pos).all(axis=1)
        d = pos[None, ok, :] - wp[:, None, :]  # (W, T, 3)
        if ok.any():
            d3 = np.sqrt((d * d).sum(axis=-1)).min(axis=1)
            d2 = np.hypot(d[..., 0], d[..., 1]).min(axis=1)
            out["waypoint_min_distance_m"] = [_f(x) for x in d3]
            out["waypoint_min_distance_horizontal_m"] = [_f(x) for x in d2]
            out["waypoint_miss_m"] = _f(d3.max())
            out["waypoint_miss_horizontal_m"] = _f(d2.max())
        else:
            out["waypoint_miss_m"] = None
            out["waypoint_miss_horizontal_m"] = None
    return out


def ellipse_metrics(
    formation: FormationTrace, edge_window_s: float = EDGE_WINDOW_S
) -> dict[str, Any]:
    """Axis ratio ``q = max(a, b) / min(a, b)`` of the broadcast ellipse (``a = R*``,
    ``b = R*/gamma``) over the run: start/end medians over ``edge_window_s``, min, max, the drop
    from the start to the minimum and how much of it was recovered by the end."""
    t = np.asarray(formation.times, dtype=float)
    g = np.asarray(formation.gamma, dtype=float)
    rs = np.asarray(formation.r_star, dtype=float)
    ok = np.isfinite(g) & (g > 0) & np.isfinite(t)
    if not ok.any():
        return {"ellipse_axis_ratio_min": None, "ellipse_axis_ratio_max": None}
    t, g, rs = t[ok], g[ok], rs[ok]
    q = np.maximum(g, 1.0 / g)
    start = float(np.median(q[t <= t[0] + edge_window_s]))
    end = float(np.median(q[t >= t[-1] - edge_window_s]))
    qmin, qmax = float(q.min()), float(q.max())
    drop = start - qmin
    return {
        "ellipse_axis_ratio_start": start,
        "ellipse_axis_ratio_end": end,
        "ellipse_axis_ratio_min": qmin,
        "ellipse_axis_ratio_max": qmax,
        "ellipse_axis_ratio_change": _f((qmax - qmin) / qmax),
        "ellipse_axis_ratio_drop": _f(drop / start),
        "ellipse_axis_ratio_recovery": _f((end - qmin) / drop) if drop > 1e-9 else None,
        "r_star_min_m": _f(np.nanmin(rs)),
        "r_star_max_m": _f(np.nanmax(rs)),
    }


def radio_metrics(trace: Trace) -> dict[str, Any]:
    """Delivery ratio and longest gap per directed link, and their totals."""
    links = []
    for link in trace.radio:
        ratio = link.delivered / link.sent if link.sent else None
        links.append(
            {
                "src": int(link.src),
                "dst": int(link.dst),
                "sent": int(link.sent),
                "delivered": int(link.delivered),
                "delivery_ratio": _f(ratio),
                "longest_gap_s": _f(link.longest_gap_s),
            }
        )
    sent = sum(x["sent"] for x in links)
    ratios = [x["delivery_ratio"] for x in links if x["delivery_ratio"] is not None]
    gaps = [x["longest_gap_s"] for x in links if x["longest_gap_s"] is not None]
    return {
        "radio_links": links,
        "radio_delivery_ratio": _f(sum(x["delivered"] for x in links) / sent) if sent else None,
        "radio_min_delivery_ratio": min(ratios) if ratios else None,
        "radio_longest_gap_s": max(gaps) if gaps else None,
    }


def _width_keys(bw: BandWidths, fs: FormationSeries) -> dict[str, Any]:
    """The widths reported: the first recorded ones and their range over the formation's span."""
    out: dict[str, Any] = {
        "band_inner_m": _f(bw.dr_in),
        "band_outer_m": _f(bw.dr_out),
        "dr_avoid_m": _f(bw.dr_avoid),
    }
    for key, name in (("band_inner", "dr_in"), ("band_outer", "dr_out"), ("dr_avoid", "dr_avoid")):
        values = getattr(fs, name)[fs.valid]
        values = values[np.isfinite(values)]
        out[f"{key}_min_m"] = _f(values.min()) if values.size else None
        out[f"{key}_max_m"] = _f(values.max()) if values.size else None
    return out


def compute(
    trace: Trace,
    params: Any = None,
    *,
    threshold: float = OCCUPANCY_THRESHOLD,
    max_dip_s: float = MAX_DIP_S,
    edge_window_s: float = EDGE_WINDOW_S,
) -> dict[str, Any]:
    """All metrics of one run (docs/metrics.md).

    The band widths and ``R*``, ``gamma``, heading are the broadcast ones of ``trace.formation``
    at each sample; ``params`` (a FormationParams or any object with ``dr_in``, ``dr_out``,
    ``dr_avoid``) supplies a width only when the trace recorded none. Returns the swarm metrics,
    with the per-vehicle metrics under ``"vehicles"`` keyed by integer system id.
    """
    followers = sorted(trace.followers(), key=lambda v: v.sysid)
    grid = time_grid(followers)
    n = len(followers)
    fs = formation_at(trace.formation, grid, params)
    for name in WIDTHS:
        if fs.valid.any() and not np.isfinite(getattr(fs, name)[fs.valid]).any():
            raise ValueError(f"trace.formation records no {name} and params gives none")
    out: dict[str, Any] = {"followers": n}
    out.update(_width_keys(band_widths(trace, params), fs))
    vehicles: dict[int, dict[str, Any]] = {
        v.sysid: {"kind": v.kind, "role": v.role} for v in trace.vehicles.values()
    }
    truth = np.full((n, len(grid), 2), np.nan)
    seen = np.full((n, len(grid), 2), np.nan)
    span = np.zeros((n, len(grid)), bool)
    for k, v in enumerate(followers):
        truth[k] = resample(v, grid)[:, :2]
        estimate = v.extra.get("estimate")
        seen[k] = resample(v, grid, estimate)[:, :2] if estimate is not None else truth[k]
        span[k] = span_mask(v, grid)
    center, reference = true_center(trace, grid, fs)
    out["band_reference"] = reference
    judged = span & fs.valid
    fix = np.isfinite(seen).all(axis=-1)

    true_view = judge_band(truth, fix, judged & np.isfinite(center).all(axis=-1), center, fs)
    seen_view = judge_band(seen, fix, judged, fs.center, fs)
    truth_keys, after = band_metrics(grid, true_view, threshold, max_dip_s)
    seen_keys, seen_after = band_metrics(grid, seen_view, threshold, max_dip_s, "_estimate")
    out.update(truth_keys)
    out.update(seen_keys)
    out["no_fix_samples"] = int((judged & ~fix).sum())
    gps_err = np.hypot(*(seen - truth).transpose(2, 0, 1))
    out["gps_error_rms_m"] = _rms(np.where(judged, gps_err, np.nan))
    centre_err = np.hypot(*(fs.center - center).T)
    out["formation_center_error_rms_m"] = _rms(np.where(fs.valid, centre_err, np.nan))

    reached = out["band_reached_time_s"]
    window = (grid >= reached) & fs.valid if reached is not None else fs.valid.copy()
    xy = np.where(judged[..., None], truth, np.nan)
    if n >= 2:
        min_all, min_win, flat, min_ratio, i, j = _pair_distances(truth, window, fs.dr_avoid)
        out["min_pair_distance_m"] = _f(min_win.min()) if flat.size else None
        out["p5_pair_distance_m"] = _f(np.percentile(flat, 5)) if flat.size else None
        out["min_pair_distance_all_m"] = _f(min_all.min())
        out["min_pair_distance_over_avoid"] = _f(min_ratio) if flat.size else None
        per_win = _per_vehicle_min(min_win, i, j, n)
        per_all = _per_vehicle_min(min_all, i, j, n)
        cv = spacing_cv(xy[:, after], center[after], fs.heading[after], fs.gamma[after])
        out["spacing_uniformity"] = _nanmean(cv)
    else:
        for key in (
            "min_pair_distance_m",
            "p5_pair_distance_m",
            "min_pair_distance_all_m",
            "min_pair_distance_over_avoid",
            "spacing_uniformity",
        ):
            out[key] = None
        per_win = per_all = np.full(n, np.inf)

    for k, v in enumerate(followers):
        mine = vehicles[v.sysid]
        for view, mask, suffix in ((true_view, after, ""), (seen_view, seen_after, "_estimate")):
            ok = view.observed[k, mask]
            mine["band_occupancy" + suffix] = (
                _f(view.in_band[k, mask][ok].mean()) if ok.any() else None
            )
            mine["rms_radial_error_m" + suffix] = _rms(view.err[k, mask])
            own = np.where(view.observed[k], view.in_band[k].astype(float), np.nan)
            mine["convergence_time_s" + suffix] = _f(convergence_time(grid, own, 0.5, max_dip_s))
        mine["no_fix_samples"] = int((judged[k] & ~fix[k]).sum())
        mine["min_pair_distance_m"] = _f(per_win[k])
        mine["min_pair_distance_all_m"] = _f(per_all[k])

    out.update(_convoy_metrics(trace, followers, grid, truth, vehicles))
    out.update(ellipse_metrics(trace.formation, edge_window_s))
    leader = leader_of(trace)
    out["leader_sysid"] = leader.sysid if leader is not None else None
    for v in trace.vehicles.values():
        if v.role in ("alpha", "convoy"):
            wps = trace.waypoints if v is leader else None
            vehicles[v.sysid].update(leader_metrics(v, wps))
    if leader is not None:
        out.update({k: x for k, x in vehicles[leader.sysid].items() if k not in ("kind", "role")})
    out.update(radio_metrics(trace))
    out["vehicles"] = vehicles
    return out


def _convoy_metrics(
    trace: Trace,
    followers: list[VehicleTrace],
    grid: np.ndarray,
    xy: np.ndarray,
    vehicles: dict[int, dict[str, Any]],
) -> dict[str, Any]:
    """Horizontal distance from every follower to every convoy vehicle, over the whole run."""
    convoy = [v for v in trace.vehicles.values() if v.role == "convoy"]
    if not convoy or not followers:
        return {}
    cxy = np.stack([resample(v, grid)[:, :2] for v in convoy])  # (C, T, 2)
    d = xy[:, None] - cxy[None]  # (N, C, T, 2)
    dist = np.hypot(d[..., 0], d[..., 1])
    dist = np.where(np.isfinite(dist), dist, np.inf).min(axis=1)  # (N, T): the nearest one
    per = dist.min(axis=1)
    for k, v in enumerate(followers):
        vehicles[v.sysid]["convoy_min_distance_m"] = _f(per[k])
    out: dict[str, Any] = {"convoy_min_distance_m": _f(per.min())}
    clearance = trace.convoy_clearance_m
    out["convoy_clearance_m"] = _f(clearance)
    if clearance is not None:
        intrusions = int((dist < clearance).sum())
        out["convoy_intrusions"] = intrusions
        out["convoy_clearance_entered"] = intrusions > 0
        out["convoy_clearance_margin_m"] = _f(per.min() - clearance)
    return out


def split(metrics: Mapping[str, Any]) -> tuple[dict[str, Any], dict[int, dict[str, Any]]]:
    """``compute``'s result as (swarm metrics without ``vehicles``, per-vehicle metrics)."""
    swarm = {k: v for k, v in metrics.items() if k != "vehicles"}
    return swarm, dict(metrics.get("vehicles", {}))
