"""Wind gusts: statistics match the configuration; determinism for a seed."""

from __future__ import annotations

import numpy as np
import pytest

from sitl.model_params import WindParams
from sitl.wind import Wind


def series(params: WindParams, seed: int, n: int, dt: float) -> np.ndarray:
    wind = Wind(params, np.random.default_rng(seed))
    out = np.empty((n, 3))
    for k in range(n):
        wind.step(dt)
        out[k] = (wind.east, wind.north, wind.up)
    return out


def test_mean_std_and_correlation_time_match_config() -> None:
    params = WindParams(mean_enu_mps=(4.0, -2.0, 0.0), gust_std_mps=(1.5, 1.0, 0.5),
                        gust_tau_s=(2.0, 2.0, 0.5))
    dt = 0.05
    # 40 independent runs of 400 s: ~200 correlation times each.
    runs = np.stack([series(params, seed, 8000, dt) for seed in range(40)])
    flat = runs.reshape(-1, 3)
    mean, std = flat.mean(axis=0), flat.std(axis=0)
    # Standard error of the mean ~ sigma * sqrt(2 tau / T_total) ~ 1.5 * 0.011.
    assert mean == pytest.approx(params.mean_enu_mps, abs=0.07)
    assert std == pytest.approx(params.gust_std_mps, rel=0.05)
    for axis in range(3):
        lag = round(params.gust_tau_s[axis] / dt)
        x = runs[:, :, axis] - params.mean_enu_mps[axis]
        rho = (x[:, lag:] * x[:, :-lag]).mean() / (x * x).mean()
        assert rho == pytest.approx(np.exp(-1.0), abs=0.05)


def test_statistics_independent_of_step() -> None:
    params = WindParams(gust_std_mps=(1.0, 1.0, 1.0), gust_tau_s=(1.0, 1.0, 1.0))
    coarse = np.concatenate([series(params, s, 2000, 0.1) for s in range(20)])
    assert coarse.std(axis=0) == pytest.approx([1.0, 1.0, 1.0], rel=0.06)


def test_deterministic_for_a_seed_and_calm_without_gusts() -> None:
    params = WindParams(mean_enu_mps=(1.0, 2.0, 0.0), gust_std_mps=(0.8, 0.8, 0.2))
    assert np.array_equal(series(params, 5, 500, 0.0025), series(params, 5, 500, 0.0025))
    assert not np.array_equal(series(params, 5, 500, 0.0025), series(params, 6, 500, 0.0025))
    calm = Wind(WindParams(mean_enu_mps=(1.0, 2.0, 0.5)))
    calm.step(0.1)
    assert calm.velocity.tolist() == [1.0, 2.0, 0.5]
    assert calm.gust.tolist() == [0.0, 0.0, 0.0]
