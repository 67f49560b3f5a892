"""Formation metrics computed from a recorded run (:class:`sitl.trace.Trace`).

Every metric is defined in ``docs/metrics.md``; the names there are the keys here. The result of
:func:`compute` is plain JSON-ready data (floats, ints, bools, lists, ``None`` for undefined), so
it goes into ``report.json`` as it is.

All follower series are put on one time grid (the union of the followers' sample times; the world
records every vehicle on the same ticks, so this is normally exactly those ticks) and the broadcast
formation is interpolated onto it. Everything is vectorised over followers and samples.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from sitl.trace import FormationTrace, Trace, VehicleTrace

OCCUPANCY_THRESHOLD = 0.9
MAX_DIP_S = 2.0
EDGE_WINDOW_S = 10.0
_ARC_TABLE = 360
_PAIR_CHUNK = 512


@dataclass(frozen=True)
class BandWidths:
    """Band and avoidance widths used by the metrics (metres)."""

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


def band_widths(trace: Trace, params: Any = None) -> BandWidths:
    """Band widths from ``params`` (a FormationParams or any object with the attributes), falling
    back, attribute by attribute, to the values recorded in ``trace.formation``."""
    f = trace.formation

    def pick(name: str) -> float:
        value = getattr(params, name, None) if params is not None else None
        return float(getattr(f, name) if value is None else value)

    return BandWidths(pick("dr_in"), pick("dr_out"), pick("dr_avoid"))


def formation_at(formation: FormationTrace, times: np.ndarray) -> FormationSeries:
    """The broadcast formation at ``times``: linear interpolation between recorded samples (the
    heading unwrapped first), valid only inside ``[formation.times[0], formation.times[-1]]``."""
    times = np.asarray(times, dtype=float)
    ft = np.asarray(formation.times, dtype=float)
    if ft.size == 0:
        nan = np.full(times.shape, np.nan)
        return FormationSeries(
            np.full(times.shape + (2,), np.nan), nan, nan, nan, np.zeros(times.shape, bool)
        )
    center = np.asarray(formation.center, dtype=float).reshape(-1, 2)
    heading = np.unwrap(np.asarray(formation.heading, dtype=float))
    cx = np.interp(times, ft, center[:, 0])
    cy = np.interp(times, ft, center[:, 1])
    hd = np.interp(times, ft, heading)
    rs = np.interp(times, ft, np.asarray(formation.r_star, dtype=float))
    gm = np.interp(times, ft, np.asarray(formation.gamma, dtype=float))
    tol = 1e-9
    valid = (times >= ft[0] - tol) & (times <= ft[-1] + tol)
    return FormationSeries(np.stack([cx, cy], axis=-1), hd, rs, gm, valid)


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


def time_grid(vehicles: list[VehicleTrace]) -> np.ndarray:
    """The union of the vehicles' sample times, sorted."""
    if not vehicles:
        return np.zeros(0)
    return np.unique(np.concatenate([np.asarray(v.times, dtype=float) for v in vehicles]))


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
    inside = (times >= vt[0]) & (times <= vt[-1])
    for k in range(flat.shape[1]):
        out[inside, k] = np.interp(times[inside], vt, flat[:, k])
    return out.reshape((len(times),) + src.shape[1:])


def convergence_time(
    times: np.ndarray,
    occupancy: np.ndarray,
    threshold: float = OCCUPANCY_THRESHOLD,
    max_dip_s: float = MAX_DIP_S,
) -> float | None:
    """First time after which the per-sample occupancy stays ``>= threshold``, ignoring dips: a
    run of samples below the threshold that has good samples on both sides and lasts at most
    ``max_dip_s`` (from its first bad sample to the next good one). NaN samples (no follower
    observable) are skipped. ``None`` when the run ends below the threshold."""
    keep = np.isfinite(occupancy)
    t = np.asarray(times, dtype=float)[keep]
    occ = np.asarray(occupancy, dtype=float)[keep]
    if t.size == 0:
        return None
    bad = occ < threshold
    if not bad.any():
        return float(t[0])
    edges = np.diff(np.concatenate([[0], bad.astype(np.int8), [0]]))
    starts = np.flatnonzero(edges == 1)
    ends = np.flatnonzero(edges == -1)  # index of the first good sample after the run
    for s, e in zip(starts[::-1], ends[::-1], strict=True):
        if e >= t.size:
            return None
        dip = s > 0 and (t[e] - t[s]) <= max_dip_s
        if not dip:
            return float(t[e])
    return float(t[0])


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


def spacing_cv(xy: np.ndarray, fs: FormationSeries) -> np.ndarray:
    """Per sample, std/mean of the gaps between neighbouring followers along the ring (arc length
    of the ellipse ``r = R*`` between their eccentric anomalies, including the wrap-around gap).
    ``xy`` (N, T, 2); NaN where fewer than two followers are observable."""
    n, t = xy.shape[:2]
    out = np.full(t, np.nan)
    if n < 2 or t == 0:
        return out
    xr, yr = formation_frame(xy, fs.center, fs.heading)
    theta = np.arctan2(fs.gamma * yr, xr)
    gam = np.where(np.isfinite(fs.gamma) & (fs.gamma > 0), fs.gamma, 1.0)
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


def _pair_distances(xy: np.ndarray, after: np.ndarray):
    """Horizontal pairwise distances of followers ``xy`` (N, T, 2), chunked over time.

    Returns (per-pair min over all samples (P,), per-pair min after convergence (P,), all
    distances after convergence (finite, flattened), pair index arrays)."""
    n, t = xy.shape[:2]
    i, j = np.triu_indices(n, 1)
    min_all = np.full(len(i), np.inf)
    min_after = np.full(len(i), np.inf)
    collected = []
    for a in range(0, t, _PAIR_CHUNK):
        b = min(t, a + _PAIR_CHUNK)
        d = xy[i, a:b] - xy[j, a:b]
        dist = np.hypot(d[..., 0], d[..., 1])  # (P, chunk)
        masked = np.where(np.isfinite(dist), dist, np.inf)
        min_all = np.minimum(min_all, masked.min(axis=1, initial=np.inf))
        sel = after[a:b]
        if sel.any():
            part = masked[:, sel]
            min_after = np.minimum(min_after, part.min(axis=1, initial=np.inf))
            collected.append(part[np.isfinite(part)])
    flat = np.concatenate(collected) if collected else np.zeros(0)
    return min_all, min_after, flat, i, j


def _per_vehicle_min(pair_min: np.ndarray, i: np.ndarray, j: np.ndarray, n: int) -> np.ndarray:
    out = np.full(n, np.inf)
    np.minimum.at(out, i, pair_min)
    np.minimum.at(out, j, pair_min)
    return out


def _leader(trace: Trace) -> VehicleTrace | None:
    for role in ("alpha", "convoy"):
        found = sorted(
            (v for v in trace.vehicles.values() if v.role == role), key=lambda v: v.sysid
        )
        if found:
            return found[0]
    return None


def leader_metrics(vehicle: VehicleTrace, waypoints: np.ndarray | None) -> dict[str, Any]:
    """Hover/track error against ``extra["target"]`` and distance to each waypoint."""
    out: dict[str, Any] = {}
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


def compute(
    trace: Trace,
    params: Any = None,
    *,
    threshold: float = OCCUPANCY_THRESHOLD,
    max_dip_s: float = MAX_DIP_S,
    edge_window_s: float = EDGE_WINDOW_S,
) -> dict[str, Any]:
    """All metrics of one run (docs/metrics.md).

    ``params`` supplies ``dr_in``, ``dr_out`` and ``dr_avoid`` (a FormationParams or any object
    with those attributes; missing ones come from ``trace.formation``). ``R*`` and ``gamma`` are
    the broadcast ones of ``trace.formation`` at each sample. Returns the swarm metrics, with the
    per-vehicle metrics under ``"vehicles"`` keyed by integer system id.
    """
    bw = band_widths(trace, params)
    followers = sorted(trace.followers(), key=lambda v: v.sysid)
    grid = time_grid(followers)
    out: dict[str, Any] = {
        "followers": len(followers),
        "band_inner_m": bw.dr_in,
        "band_outer_m": bw.dr_out,
        "dr_avoid_m": bw.dr_avoid,
    }
    vehicles: dict[int, dict[str, Any]] = {
        v.sysid: {"kind": v.kind, "role": v.role} for v in trace.vehicles.values()
    }
    n = len(followers)
    fs = formation_at(trace.formation, grid)
    xy = np.full((n, len(grid), 2), np.nan)
    seen = np.full((n, len(grid), 2), np.nan)
    for k, v in enumerate(followers):
        xy[k] = resample(v, grid)[:, :2]
        estimate = v.extra.get("estimate")
        seen[k] = resample(v, grid, estimate)[:, :2] if estimate is not None else xy[k]
    xy[:, ~fs.valid] = np.nan
    seen[:, ~fs.valid] = np.nan
    gps_err = np.hypot(*(seen - xy).transpose(2, 0, 1))

    # The band is judged where the formation is defined: the followers' own position estimates
    # against the broadcast formation (what they steer by, and what the field bus and the tlog
    # carry, as in the paper's Fig. 12). Distances between vehicles use the true positions.
    r = weighted_radius(seen, fs.center, fs.heading, fs.gamma)  # (N, T)
    err = r - fs.r_star
    observed = np.isfinite(r)
    in_band = observed & (err >= -bw.dr_in) & (err <= bw.dr_out)
    count = observed.sum(axis=0)
    with np.errstate(invalid="ignore", divide="ignore"):
        occ = np.where(count > 0, in_band.sum(axis=0) / np.maximum(count, 1), np.nan)
    tc = convergence_time(grid, occ, threshold, max_dip_s) if n else None
    after = grid >= tc if tc is not None else np.ones(len(grid), bool)
    out["converged"] = tc is not None
    out["convergence_time_s"] = _f(tc)
    obs_after = observed[:, after]
    n_after = int(obs_after.sum())
    out["band_samples"] = n_after
    out["band_occupancy"] = _f(in_band[:, after].sum() / n_after) if n_after else None
    out["band_occupancy_all"] = _f(in_band.sum() / observed.sum()) if observed.any() else None
    out["rms_radial_error_m"] = _rms(err[:, after])
    out["gps_error_rms_m"] = _rms(gps_err)
    out["max_radial_error_m"] = _f(np.nanmax(np.abs(err[:, after]))) if n_after else None

    if n >= 2:
        min_all, min_after, flat, i, j = _pair_distances(xy, after)
        out["min_pair_distance_m"] = _f(min_after.min()) if flat.size else None
        out["p5_pair_distance_m"] = _f(np.percentile(flat, 5)) if flat.size else None
        out["min_pair_distance_all_m"] = _f(min_all.min())
        mp = out["min_pair_distance_m"]
        out["min_pair_distance_over_avoid"] = _f(mp / bw.dr_avoid) if mp is not None else None
        per_after = _per_vehicle_min(min_after, i, j, n)
        per_all = _per_vehicle_min(min_all, i, j, n)
        cv = spacing_cv(
            xy[:, after],
            FormationSeries(
                fs.center[after],
                fs.heading[after],
                fs.r_star[after],
                fs.gamma[after],
                fs.valid[after],
            ),
        )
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
        per_after = per_all = np.full(n, np.inf)

    for k, v in enumerate(followers):
        ok = observed[k, after]
        mine = vehicles[v.sysid]
        mine["band_occupancy"] = _f(in_band[k, after][ok].mean()) if ok.any() else None
        mine["rms_radial_error_m"] = _rms(err[k, after])
        own_occ = np.where(observed[k], in_band[k].astype(float), np.nan)
        mine["convergence_time_s"] = _f(convergence_time(grid, own_occ, 0.5, max_dip_s))
        mine["min_pair_distance_m"] = _f(per_after[k])
        mine["min_pair_distance_all_m"] = _f(per_all[k])

    out.update(_convoy_metrics(trace, followers, grid, xy, vehicles))
    out.update(ellipse_metrics(trace.formation, edge_window_s))
    leader = _leader(trace)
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
    dist = np.hypot(d[..., 0], d[..., 1]).min(axis=1)  # (N, T): to the nearest convoy vehicle
    dist = np.where(np.isfinite(dist), dist, np.inf)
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
