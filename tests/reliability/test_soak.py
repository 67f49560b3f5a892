"""The soak's quick form in the default run (tests/reliability/soak.py; the two-hour soak is
``python -m tests.reliability.soak --hours 2``): 200 simulated seconds (a fault cycle and a half),
every state and output finite, RSS growth after the warm-up below 20 MB."""

from __future__ import annotations

import pytest
import soak

pytestmark = pytest.mark.scenario


def test_soak_short() -> None:
    result = soak.run(hours=200.0 / 3600.0)
    assert result["faults_applied"] >= 6, result
    assert result["non_finite_count"] == 0, result["non_finite"]
    assert result["rss_growth_mb"] < 20.0, result
    assert result["crashed"] == [], result
    assert sum(c["core_gps_rejected"] for c in result["ugv_core"].values()) > 0, result
    assert sum(c["core_leader_lost"] for c in result["ugv_core"].values()) >= 6, result
    assert result["ok"]
