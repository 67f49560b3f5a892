"""``sitl report LOG...``: a run's formation metrics and figures from the vehicles' onboard logs.

After a field day the vehicles' own tlogs (:mod:`companion.daemons.onboard_log`) are all there
is: no truth. This command rebuilds the run as the vehicles saw it (:mod:`sitl.onboard_trace`:
each vehicle's own position estimate, the formation its first follower steered by) and judges
it with the simulator's own code, :func:`sitl.metrics.compute` and :func:`sitl.plots.save_all`.
Only the keys that :mod:`sitl.metrics` computes from the followers' estimates and the broadcast
formation are reported (:func:`onboard_keys`: every ``*_estimate`` key, the band widths, the
ellipse, the follower count, the samples without a fix); every key that needs the vehicles' true
positions (the truth-judged band, pair distances, the UAV's waypoint and hover errors, the
landing, the radio counters) is listed under ``not_from_onboard_logs`` instead, not guessed.

On a simulated run's onboard logs (``sitl run --onboard-logs``) the keys agree with its
``report.json``: ``--compare out/<run>/report.json`` prints both and exits 1 if one differs
beyond the tolerance (docs/onboard-logs.md). Writes ``onboard-report.json`` and the figures to
``--out`` (default: ``report/`` beside the first log).

Exit status: 0, or 1 when ``--compare`` found a difference, 2 for logs or options that cannot be
used (the file and the problem on stderr).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from sitl.onboard_read import LogReadError, read_logs
from sitl.onboard_trace import ReplayOptions, onboard_trace

__all__ = ["NOT_FROM_LOGS", "REPORT_NAME", "build", "compare", "main", "onboard_keys"]

REPORT_NAME = "onboard-report.json"
#: what the listed keys would need and the logs do not hold
NOT_FROM_LOGS = ("judged on the vehicles' true positions (docs/metrics.md), which no onboard "
                 "log holds; the simulator's report.json has them")
#: swarm keys judged on the broadcast formation or the followers' own estimates
_FORMATION_KEYS = frozenset({
    "followers", "no_fix_samples", "leader_sysid", "band_inner_m", "band_outer_m",
    "dr_avoid_m", "band_inner_min_m", "band_inner_max_m", "band_outer_min_m",
    "band_outer_max_m", "dr_avoid_min_m", "dr_avoid_max_m", "r_star_min_m", "r_star_max_m",
})
_VEHICLE_KEYS = frozenset({"kind", "role", "no_fix_samples"})
#: the leader's keys judged on its true track against its plan, which no log holds at all
_LEADER_TRUTH = ("waypoint_miss_m", "waypoint_miss_horizontal_m", "waypoint_min_distance_m",
                 "waypoint_min_distance_horizontal_m", "hover_rms_horizontal_m",
                 "hover_rms_vertical_m", "hover_max_horizontal_m", "hover_max_vertical_m")
#: relative and absolute tolerance of ``--compare`` (float round-off; see docs/onboard-logs.md)
REL_TOL = 1e-9
ABS_TOL = 1e-9


def onboard_keys(name: str, vehicle: bool = False) -> bool:
    """Whether a metric of that name can come from onboard logs."""
    if name.endswith("_estimate"):
        return True
    if vehicle:
        return name in _VEHICLE_KEYS
    return name in _FORMATION_KEYS or name.startswith("ellipse_axis_ratio")


def build(paths: list[str | Path], opts: ReplayOptions | None = None
          ) -> tuple[dict[str, Any], Any]:
    """The onboard report of the logs at ``paths`` and the trace it judged."""
    from sitl import metrics
    from sitl.report import jsonable

    logs = read_logs(paths)
    trace, info = onboard_trace(logs, opts)
    values = metrics.compute(trace)
    swarm, per = metrics.split(values)
    kept = {k: v for k, v in swarm.items() if onboard_keys(k)}
    left = sorted({k for k in swarm if not onboard_keys(k)} | set(_LEADER_TRUTH))
    vehicles: dict[str, dict[str, Any]] = {}
    for sysid, entry in sorted(per.items()):
        vehicles[str(sysid)] = {k: v for k, v in entry.items() if onboard_keys(k, vehicle=True)}
        left.extend(sorted(f"vehicles.{sysid}.{k}" for k in entry
                           if not onboard_keys(k, vehicle=True)))
    report = {
        "source": "onboard logs",
        "t0_unix_s": info["t0_us"] / 1e6,
        "assumed": {k: v for k, v in info.items() if k != "t0_us"},
        "logs": [log.summary() for log in logs.values()],
        "metrics": kept,
        "vehicles": vehicles,
        "not_from_onboard_logs": {"why": NOT_FROM_LOGS, "keys": left},
    }
    return jsonable(report), trace


def _same(a: Any, b: Any, rel_tol: float, abs_tol: float) -> bool:
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None:
        return a == b
    if isinstance(a, int | float) and isinstance(b, int | float):
        return math.isclose(float(a), float(b), rel_tol=rel_tol, abs_tol=abs_tol)
    return a == b


def compare(onboard: dict[str, Any], simulated: dict[str, Any], rel_tol: float = REL_TOL,
            abs_tol: float = ABS_TOL) -> list[dict[str, Any]]:
    """Every onboard key against a simulator ``report.json``: ``{key, onboard, report,
    agree}``, swarm keys first, then ``vehicles.<sysid>.<key>``."""
    rows = []
    sim_metrics = simulated.get("metrics", {})
    for key, value in onboard["metrics"].items():
        other = sim_metrics.get(key)
        rows.append({"key": key, "onboard": value, "report": other,
                     "agree": _same(value, other, rel_tol, abs_tol)})
    sim_vehicles = simulated.get("vehicles", {})
    for sysid, entry in onboard["vehicles"].items():
        theirs = sim_vehicles.get(sysid, {})
        for key, value in entry.items():
            other = theirs.get(key)
            rows.append({"key": f"vehicles.{sysid}.{key}", "onboard": value, "report": other,
                         "agree": _same(value, other, rel_tol, abs_tol)})
    return rows


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.6g}"
    return "-" if value is None else str(value)


def summary(report: dict[str, Any]) -> str:
    """The report for the terminal: the logs, the metrics, what is not in them."""
    lines = [f"onboard logs of {len(report['logs'])} vehicles, t0 = {report['t0_unix_s']:.3f} "
             f"(Unix s), formation as vehicle {report['assumed']['formation_from']} used it"]
    for log in report["logs"]:
        notes = []
        if log["truncated_parts"]:
            notes.append(f"{log['truncated_parts']} part(s) cut short, "
                         f"{log['truncated_bytes']} bytes dropped")
        notes.extend(log["missing_parts"])
        lines.append(f"  vehicle {log['sysid']}: {len(log['files'])} file(s), "
                     f"{log['records']} records" + (f" ({'; '.join(notes)})" if notes else ""))
    width = max(len(k) for k in report["metrics"]) if report["metrics"] else 0
    lines += ["", *(f"{k:<{width}}  {_cell(v)}" for k, v in report["metrics"].items())]
    lines += ["", f"not from onboard logs ({report['not_from_onboard_logs']['why']}):",
              "  " + ", ".join(k for k in report["not_from_onboard_logs"]["keys"]
                               if not k.startswith("vehicles."))]
    return "\n".join(lines)


def _origin(text: str) -> tuple[float, float, float]:
    parts = [float(x) for x in text.split(",")]
    if len(parts) not in (2, 3) or not all(math.isfinite(x) for x in parts):
        raise argparse.ArgumentTypeError(f"expected LAT,LON[,ALT] in degrees and metres, "
                                         f"got {text!r}")
    lat, lon, alt = (*parts, 0.0)[:3]
    if not (-90 <= lat <= 90 and -180 <= lon <= 180):
        raise argparse.ArgumentTypeError(f"latitude or longitude out of range in {text!r}")
    return lat, lon, alt


def _role(text: str) -> tuple[int, str]:
    sysid, sep, role = text.partition("=")
    if not sep or not sysid.isdigit() or role not in ("alpha", "beta", "convoy"):
        raise argparse.ArgumentTypeError(f"expected SYSID=alpha|beta|convoy, got {text!r}")
    return int(sysid), role


def _options(args: argparse.Namespace) -> ReplayOptions:
    """The replay options: the defaults, a daemon config's values, then the options given."""
    fields: dict[str, Any] = {}
    if args.config is not None:
        fields.update(config_options(args.config))
    if args.origin is not None:
        fields["origin"] = args.origin
    if args.leader_timeout is not None:
        fields["leader_timeout_s"] = args.leader_timeout
    fields["rate_hz"] = args.rate
    fields["roles"] = dict(args.role)
    return ReplayOptions(**fields)


def config_options(path: str) -> dict[str, Any]:
    """What a follower's daemon config (``kind: ugv`` or ``uav``) says of the replay: the field
    origin, the vehicle link's and the leader's timeouts, the leader and the heading rules.
    Raises ``companion.config.ConfigErrors`` (``file:line: field: problem``)."""
    import companion.config.uav  # noqa: F401  (registers kind: uav)
    import companion.config.ugv  # noqa: F401  (registers kind: ugv)
    from companion.config import load

    cfg = load(path).config
    o = cfg.field.origin
    out: dict[str, Any] = {"origin": (o.lat, o.lon, o.alt),
                           "position_timeout_s": float(cfg.links.vehicle.timeout_s)}
    leader = getattr(cfg, "leader", None)
    if leader is not None:
        out["leader_timeout_s"] = float(leader.timeout_s)
        out["leader"] = int(leader.sysid)
    formation = getattr(cfg, "formation", None)
    if formation is not None:
        beyond = formation.beyond_paper
        out["heading_rate_deg_s"] = beyond.heading_rate_deg_s
        out["heading_hold_s"] = float(beyond.heading_hold_s)
    return out


def main(argv: list[str]) -> int:
    parser = argparse.ArgumentParser(prog="sitl report", description=__doc__.splitlines()[0])
    parser.add_argument("logs", nargs="+", metavar="LOG",
                        help="onboard tlogs (onboard-<sysid>-<start>-<part>.tlog), any order")
    parser.add_argument("--out", help="output directory (default: report/ beside the first log)")
    parser.add_argument("--config", metavar="FILE",
                        help="a follower's daemon config: field origin, timeouts, leader, "
                             "heading rules (default: the config defaults, origin from the logs)")
    parser.add_argument("--origin", type=_origin, metavar="LAT,LON[,ALT]",
                        help="field origin of the ENU frame (default: --config's, else the "
                             "first position in the logs)")
    parser.add_argument("--leader-timeout", type=float, metavar="S",
                        help="the followers' leader.timeout_s (default: --config's, else 1)")
    parser.add_argument("--rate", type=float, default=10.0, metavar="HZ",
                        help="samples per second of the rebuilt run (default 10, the "
                             "simulator's record_hz)")
    parser.add_argument("--role", type=_role, action="append", default=[],
                        metavar="SYSID=ROLE", help="a vehicle's role when the logs cannot say "
                                                   "(convoy members); repeatable")
    parser.add_argument("--compare", metavar="REPORT",
                        help="a simulated run's report.json: print both, exit 1 on a difference")
    parser.add_argument("--no-figures", action="store_true", help="write no figures")
    args = parser.parse_args(argv)
    if not args.rate > 0:
        parser.error(f"--rate must be > 0, got {args.rate}")
    try:
        report, trace = build(args.logs, _options(args))
    except (LogReadError, ValueError, OSError) as exc:
        print(f"sitl report: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else Path(args.logs[0]).parent / "report"
    out.mkdir(parents=True, exist_ok=True)
    (out / REPORT_NAME).write_text(json.dumps(report, indent=2, allow_nan=False) + "\n")
    if not args.no_figures:
        from sitl import plots

        plots.save_all(trace, None, out)
    print(summary(report))
    print(f"report:  {out / REPORT_NAME}")
    if args.compare is None:
        return 0
    return _print_comparison(report, args.compare)


def _print_comparison(report: dict[str, Any], path: str) -> int:
    from sitl.report import load_report

    try:
        simulated = load_report(path)
    except (OSError, ValueError) as exc:
        print(f"sitl report: --compare {path}: {exc}", file=sys.stderr)
        return 2
    rows = compare(report, simulated)
    width = max(len(r["key"]) for r in rows) if rows else 0
    print(f"\n{'key':<{width}}  {'onboard':>12}  {'report.json':>12}")
    for r in rows:
        mark = "" if r["agree"] else "  DIFFERS"
        print(f"{r['key']:<{width}}  {_cell(r['onboard']):>12}  {_cell(r['report']):>12}{mark}")
    differ = sum(not r["agree"] for r in rows)
    print(f"\n{len(rows) - differ} of {len(rows)} keys agree with {path} "
          f"(relative and absolute tolerance {REL_TOL:g})")
    return 1 if differ else 0
