"""``companion fuzzy build``: the helicopter rule bases from a few named gains (paper section 3).

The paper's rule text is not public (it is in Garcia 2008), but section 3 gives the reasoning that
produced it; this builder evaluates that reasoning at every combination of set peaks and stores
the result as the consequent of that rule. Between the peaks the Sugeno engine interpolates.

Roll / pitch (section 3.1; one table, applied on the lateral and on the longitudinal axis), inputs
``e`` position error (target - position along the axis), ``v`` velocity, ``theta`` tilt toward the
axis' positive direction, ``a`` acceleration::

    v_des     = clip(k_position * e, +-max_velocity)          desired velocity from position error
    theta_des = clip(k_velocity * (v_des - v), +-max_angle)   desired tilt from velocity error
    rate      = k_angle * (theta_des - theta) - k_accel * a   desired rate, reduced by acceleration
    output    = clip(rate / full_scale_rate, -1, 1)

Collective (section 3.2), inputs altitude error, vertical velocity, vertical acceleration::

    vz_des = clip(k_position * e, +-max_climb)
    az_des = clip(k_velocity * (vz_des - vz), +-max_accel)
    output = clip(k_accel * (az_des - az), -1, 1)             0 = the trimmed hover collective

Both position tables may carry an integrator (not part of the paper's tables; see
companion/uav/hover.py): ``integral_per_s``, ``integral_zone_m``, ``integral_limit_m`` and
``integral_still_mps`` are written as the controller's ``integral`` section (``integral_per_s =
0``: none).

Yaw (section 3.3), input heading error (target - heading, wrapped, counter-clockwise positive)::

    output = clip(clip(k_heading * e, +-max_rate) / full_scale_rate, -1, 1)

Usage::

    companion fuzzy build --airframe maxi-joker --out configs/fuzzy/maxi-joker.yaml \
        [--set roll_pitch.k_position_per_s=0.35 ...]
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.config.rule_base import dump_rule_bases
from companion.fuzzy.engine import InputVariable, SugenoFIS

__all__ = ["AIRFRAMES", "BuildGains", "CollectiveGains", "RollPitchGains", "YawGains",
           "build_controllers", "build_text", "main"]


@dataclass(frozen=True)
class RollPitchGains:
    """Section 3.1: cascaded position -> velocity -> orientation -> rate reasoning."""

    position_range_m: float = 10.0
    velocity_range_mps: float = 5.0
    angle_range_rad: float = 0.4
    accel_range_mps2: float = 6.0
    k_position_per_s: float = 0.3
    max_velocity_mps: float = 2.5
    k_velocity_rad_per_mps: float = 0.12
    max_angle_rad: float = 0.3
    k_angle_per_s: float = 3.0
    k_accel_rad_s_per_mps2: float = 0.05
    full_scale_rate_rad_s: float = 5.0
    integral_per_s: float = 0.0
    integral_zone_m: float = 2.0
    integral_limit_m: float = 3.0
    integral_still_mps: float = 0.0


@dataclass(frozen=True)
class CollectiveGains:
    """Section 3.2: position -> vertical velocity -> vertical acceleration -> collective."""

    position_range_m: float = 6.0
    velocity_range_mps: float = 3.0
    accel_range_mps2: float = 5.0
    k_position_per_s: float = 0.5
    max_climb_mps: float = 1.5
    k_velocity_per_s: float = 1.5
    max_accel_mps2: float = 2.5
    k_accel_per_mps2: float = 0.2
    integral_per_s: float = 0.0
    integral_zone_m: float = 1.0
    integral_limit_m: float = 2.0
    integral_still_mps: float = 0.0


@dataclass(frozen=True)
class YawGains:
    """Section 3.3: heading error -> rate command for the heading-hold gyro."""

    heading_range_rad: float = math.pi
    k_heading_per_s: float = 1.5
    max_rate_rad_s: float = 1.0
    full_scale_rate_rad_s: float = 2 * math.pi


@dataclass(frozen=True)
class BuildGains:
    roll_pitch: RollPitchGains = RollPitchGains()
    collective: CollectiveGains = CollectiveGains()
    yaw: YawGains = YawGains()


AIRFRAMES: dict[str, BuildGains] = {
    # 1.8 m rotor, ~9 kg, 1350 rpm; tuned in closed loop on sitl.heli (tests/uav_flight).
    # full_scale_rate_rad_s is the roll/pitch rate of full cyclic on this rotor (7.5 deg of
    # cyclic at ~14 deg/s per deg). The ranges put each input's first set peak (range / 2) where
    # the cascade starts to saturate, so near hover the tables give the full gains instead of a
    # saturated average (e.g. position: 0.6 /s * 2 m * 0.25 rad s/m = 0.3 rad = max_angle).
    "maxi-joker": BuildGains(
        roll_pitch=RollPitchGains(
            position_range_m=4.0, velocity_range_mps=2.4, angle_range_rad=0.6,
            accel_range_mps2=6.0, k_position_per_s=0.6, max_velocity_mps=2.5,
            k_velocity_rad_per_mps=0.25, max_angle_rad=0.3, k_angle_per_s=6.0,
            k_accel_rad_s_per_mps2=0.05, full_scale_rate_rad_s=1.8, integral_per_s=0.3,
            integral_zone_m=2.0, integral_limit_m=3.0, integral_still_mps=0.3),
        collective=CollectiveGains(
            position_range_m=5.0, velocity_range_mps=2.5, accel_range_mps2=5.0,
            k_position_per_s=0.5, max_climb_mps=1.5, k_velocity_per_s=2.0, max_accel_mps2=2.5,
            k_accel_per_mps2=0.08, integral_per_s=0.1, integral_zone_m=1.0,
            integral_limit_m=3.0, integral_still_mps=0.2),
    ),
}

OUTPUTS = {
    "roll_pitch": "cyclic command on the input axis in [-1, 1]; +1 = full swash tilt toward the "
                  "axis' positive direction (lateral: roll right; longitudinal: pitch forward, "
                  "nose down)",
    "collective": "collective in [-1, 1] about the trimmed hover collective (0); +1 = maximum "
                  "blade pitch (climb)",
    "yaw": "desired heading rate as a fraction of the gyro's full-scale rate; + = "
           "counter-clockwise seen from above (heading increasing)",
}


def _sat(x: float, limit: float) -> float:
    return max(-limit, min(limit, x))


def roll_pitch_rule(g: RollPitchGains) -> Callable[..., float]:
    def rule(e: float, v: float, theta: float, a: float) -> float:
        v_des = _sat(g.k_position_per_s * e, g.max_velocity_mps)
        theta_des = _sat(g.k_velocity_rad_per_mps * (v_des - v), g.max_angle_rad)
        rate = g.k_angle_per_s * (theta_des - theta) - g.k_accel_rad_s_per_mps2 * a
        return _sat(rate / g.full_scale_rate_rad_s, 1.0)
    return rule


def collective_rule(g: CollectiveGains) -> Callable[..., float]:
    def rule(e: float, vz: float, az: float) -> float:
        vz_des = _sat(g.k_position_per_s * e, g.max_climb_mps)
        az_des = _sat(g.k_velocity_per_s * (vz_des - vz), g.max_accel_mps2)
        return _sat(g.k_accel_per_mps2 * (az_des - az), 1.0)
    return rule


def yaw_rule(g: YawGains) -> Callable[..., float]:
    def rule(e: float) -> float:
        return _sat(_sat(g.k_heading_per_s * e, g.max_rate_rad_s) / g.full_scale_rate_rad_s, 1.0)
    return rule


def _table(inputs: Sequence[InputVariable], rule: Callable[..., float]) -> np.ndarray:
    peaks = [v.peaks for v in inputs]
    table = np.empty(tuple(len(p) for p in peaks))
    for idx in itertools.product(*(range(len(p)) for p in peaks)):
        table[idx] = rule(*(float(p[i]) for p, i in zip(peaks, idx, strict=True)))
    return table


def build_controllers(gains: BuildGains) -> dict[str, SugenoFIS]:
    """The three controllers (375, 75 and 5 rules) with consequents at the set peaks."""
    rp, co, yw = gains.roll_pitch, gains.collective, gains.yaw
    rp_inputs = [
        InputVariable.uniform("position_error", -rp.position_range_m, rp.position_range_m, 5, "m"),
        InputVariable.uniform("velocity", -rp.velocity_range_mps, rp.velocity_range_mps, 5, "m/s"),
        InputVariable.uniform("angle", -rp.angle_range_rad, rp.angle_range_rad, 5, "rad"),
        InputVariable.uniform("acceleration", -rp.accel_range_mps2, rp.accel_range_mps2, 3,
                              "m/s^2"),
    ]
    co_inputs = [
        InputVariable.uniform("altitude_error", -co.position_range_m, co.position_range_m, 5, "m"),
        InputVariable.uniform("vertical_velocity", -co.velocity_range_mps, co.velocity_range_mps,
                              5, "m/s"),
        InputVariable.uniform("vertical_acceleration", -co.accel_range_mps2, co.accel_range_mps2,
                              3, "m/s^2"),
    ]
    yw_inputs = [InputVariable.uniform("heading_error", -yw.heading_range_rad,
                                       yw.heading_range_rad, 5, "rad")]
    return {
        "roll_pitch": SugenoFIS(rp_inputs, _table(rp_inputs, roll_pitch_rule(rp)), "roll_pitch"),
        "collective": SugenoFIS(co_inputs, _table(co_inputs, collective_rule(co)), "collective"),
        "yaw": SugenoFIS(yw_inputs, _table(yw_inputs, yaw_rule(yw)), "yaw"),
    }


def apply_overrides(gains: BuildGains, overrides: Sequence[str]) -> BuildGains:
    """``controller.field=value`` overrides, e.g. ``roll_pitch.k_position_per_s=0.35``."""
    for item in overrides:
        key, sep, value = item.partition("=")
        group, dot, name = key.strip().partition(".")
        if not sep or not dot:
            raise ValueError(f"override {item!r}: expected controller.field=value")
        if group not in ("roll_pitch", "collective", "yaw"):
            raise ValueError(f"override {item!r}: unknown controller {group!r}")
        section = getattr(gains, group)
        if name not in {f.name for f in dataclasses.fields(section)}:
            raise ValueError(f"override {item!r}: {group} has no gain {name!r}")
        section = dataclasses.replace(section, **{name: float(value)})
        gains = dataclasses.replace(gains, **{group: section})
    return gains


def _gain_lines(gains: BuildGains) -> list[str]:
    lines = []
    for group in ("roll_pitch", "collective", "yaw"):
        section = getattr(gains, group)
        items = [f"{f.name}={getattr(section, f.name):.6g}" for f in dataclasses.fields(section)]
        line = f"  {group}:"
        for item in items:
            if len(line) + len(item) + 1 > 96:
                lines.append(line)
                line = "   "
            line += " " + item
        lines.append(line)
    return lines


def build_text(airframe: str, out: str, overrides: Sequence[str] = ()) -> str:
    """The YAML text that ``companion fuzzy build`` writes."""
    if airframe not in AIRFRAMES:
        raise ValueError(f"unknown airframe {airframe!r} (have {sorted(AIRFRAMES)})")
    gains = apply_overrides(AIRFRAMES[airframe], overrides)
    command = f"companion fuzzy build --airframe {airframe} --out {out}"
    command += "".join(f" --set {item}" for item in overrides)
    header = "\n".join([
        f"Fuzzy rule bases for {airframe} (paper section 3). Generated: do not edit by hand;",
        "change the gains and rebuild:",
        f"  {command}",
        "Consequents are computed at the set peaks by companion/fuzzy/builder.py from the gains:",
        *_gain_lines(gains),
    ])
    return dump_rule_bases(build_controllers(gains), airframe=airframe, outputs=OUTPUTS,
                           header=header, integrals=integral_sections(gains))


def integral_sections(gains: BuildGains) -> dict[str, dict[str, float]]:
    """The ``integral`` sections of the position controllers that have one."""
    out = {}
    for name in ("roll_pitch", "collective"):
        g = getattr(gains, name)
        if g.integral_per_s > 0.0:
            out[name] = {"k_per_s": g.integral_per_s, "zone_m": g.integral_zone_m,
                         "limit_m": g.integral_limit_m, "still_mps": g.integral_still_mps}
    return out


def main(argv: Sequence[str] | None = None) -> int:
    parser = argparse.ArgumentParser(prog="companion fuzzy",
                                     description="Build the helicopter fuzzy rule bases.")
    sub = parser.add_subparsers(dest="action", required=True)
    build = sub.add_parser("build", help="compute the consequents and write the YAML")
    build.add_argument("--airframe", required=True, choices=sorted(AIRFRAMES))
    build.add_argument("--out", required=True, help="output YAML path")
    build.add_argument("--set", dest="overrides", action="append", default=[],
                       metavar="CONTROLLER.GAIN=VALUE", help="override one gain (repeatable)")
    args = parser.parse_args(list(argv) if argv is not None else None)
    try:
        text = build_text(args.airframe, args.out, args.overrides)
    except ValueError as exc:
        parser.error(str(exc))
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    Path(args.out).write_text(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
