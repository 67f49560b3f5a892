"""Kinematic point robots in the Table-1 field (sitl/kinematic.py): they end in the band with
every pair at least dR_avoid apart, around a static and a moving (1 m/s, fed forward) centre."""

from __future__ import annotations

import functools

import numpy as np
import pytest

from companion.formation import FormationParams
from sitl.kinematic import (
    clip_speed,
    main,
    random_starts_outside,
    simulate,
    static_center,
    straight_center,
    summarize,
)

T1 = FormationParams.table1()
DT, DURATION = 0.05, 120.0
MAX_SPEED, GAIN = 3.0, 1.5  # RC-truck scale: 3 m/s top speed
BAND = (T1.r_star - T1.dr_in, T1.r_star + T1.dr_out)


@functools.cache
def _run(n: int, seed: int, speed: float):
    rng = np.random.default_rng(seed)
    heading = float(rng.uniform(-np.pi, np.pi))
    center = rng.uniform(-50, 50, 2)
    # outside the band: weighted radius 12..25 (the band ends at 11), at least 1 m apart
    starts = random_starts_outside(rng, n, T1, center, heading, BAND[1] + 1, 25.0, 1.0)
    fn = straight_center(center, heading, speed) if speed else static_center(center, heading)
    return simulate(T1, starts, fn, DT, DURATION, MAX_SPEED, GAIN), starts


def _assert_in_formation(trace, last: float = 10.0):
    late = trace.times >= trace.times[-1] - last
    r = trace.radii(T1)[late]
    assert r.min() >= BAND[0], r.min()
    assert r.max() <= BAND[1], r.max()
    assert trace.min_pair_distance()[late].min() >= T1.dr_avoid


@pytest.mark.parametrize("seed", range(3))
def test_three_robots_static_centre(seed):
    trace, starts = _run(3, seed, 0.0)
    assert np.all(trace.radii(T1)[0] > BAND[1])
    _assert_in_formation(trace)


@pytest.mark.parametrize("seed", range(3))
def test_ten_robots_static_centre(seed):
    """Ten robots on the 7 m x 14 m ring (perimeter ~68 m, ~6.8 m each) with dR_avoid = 5 m is
    feasible: in this model they settle in the band, some in an inner layer near R* - dR_in."""
    trace, _ = _run(10, seed, 0.0)
    _assert_in_formation(trace)


@pytest.mark.parametrize(("n", "seed"), [(3, 0), (3, 1), (10, 0), (10, 1)])
def test_moving_centre_with_feed_forward(n, seed):
    trace, _ = _run(n, seed, 1.0)
    assert np.hypot(*(trace.centers[-1] - trace.centers[0])) == pytest.approx(DURATION)
    _assert_in_formation(trace)


def test_speed_limit_and_determinism():
    trace, starts = _run(10, 0, 1.0)
    steps = np.hypot(*np.diff(trace.positions, axis=0).transpose(2, 0, 1)) / DT
    assert steps.max() <= MAX_SPEED * (1 + 1e-12)
    rng = np.random.default_rng(0)
    heading = float(rng.uniform(-np.pi, np.pi))
    center = rng.uniform(-50, 50, 2)
    again = simulate(T1, starts, straight_center(center, heading, 1.0), DT, 20.0, MAX_SPEED, GAIN)
    n = again.times.size
    assert np.array_equal(again.positions, trace.positions[:n])
    assert trace.times.size == round(DURATION / DT) + 1


def test_clip_speed():
    v = np.array([[3.0, 4.0], [0.1, 0.0], [0.0, 0.0]])
    out = clip_speed(v, 1.0)
    assert out == pytest.approx(np.array([[0.6, 0.8], [0.1, 0.0], [0.0, 0.0]]))


def test_summary_and_validation():
    trace, _ = _run(3, 0, 0.0)
    s = summarize(trace, T1, settle=30.0)
    assert s["robots"] == 3 and s["settled_in_band_s"] < DURATION
    assert s["late_min_pair_m"] >= T1.dr_avoid
    with pytest.raises(ValueError, match="dt"):
        simulate(T1, np.zeros((1, 2)), static_center(), 0.0, 1.0, 1.0, 1.0)
    with pytest.raises(ValueError, match="max_speed"):
        simulate(T1, np.zeros((1, 2)), static_center(), 0.1, 1.0, 0.0, 1.0)


def test_main_writes_plot_and_reports(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "--duration", "120"]) == 0
    assert (tmp_path / "kinematic.png").stat().st_size > 10_000
    out = capsys.readouterr().out
    assert "inside band [4.0, 11.0]" in out and ": True" in out
