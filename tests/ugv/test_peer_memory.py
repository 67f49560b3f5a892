"""Remembered neighbours across a daemon restart (companion/nodes/peer_memory.py and
``UgvCore.remembered_peers`` / ``restore_peers``): a restarted truck still avoids a neighbour
whose own daemon died meanwhile, where it was last seen, for the rest of ``peer_memory_s``."""

from __future__ import annotations

import math

from ugv_helpers import own_state, peer

from companion.formation import FormationParams
from companion.nodes.peer_memory import PeerMemoryFile, default_path
from companion.ugv.core import FormationTarget, UgvCore, UgvCoreParams

LEADER, ME, SILENT = 1, 3, 4
ORIGIN = (47.397742, 8.545594, 488.0)


def _target(t: float) -> FormationTarget:
    return FormationTarget(center=[0.0, 0.0], heading=0.0, params=FormationParams.table1(),
                           leader=LEADER, seq=1, received_at=t)


def test_the_file_round_trips_ages_the_rows_and_drops_old_or_foreign_ones(tmp_path) -> None:
    path = tmp_path / "state" / "peers-3.json"
    memory = PeerMemoryFile(path, ORIGIN, period_s=1.0)
    assert memory.load(100.0, 30.0) == [] and memory.save_due(100.0)
    memory.save([(4, -5.0, 2.0, 0.02, 1.0), (2, 7.0, 0.0, math.nan, 28.0)], 100.0)
    assert not memory.save_due(100.5) and memory.save_due(101.0)
    rows = PeerMemoryFile(path, ORIGIN).load(103.0, 30.0)
    assert rows == [(4, -5.0, 2.0, 0.02, 4.0)]             # 28 + 3 s is past 30 s: gone
    moved = PeerMemoryFile(path, (47.0, 8.0, 488.0))
    assert moved.load(103.0, 30.0) == []                    # another field origin
    path.write_text("{not json")
    broken = PeerMemoryFile(path, ORIGIN)
    assert broken.load(103.0, 30.0) == [] and broken.errors == 1
    assert default_path(3, {}) is None
    assert default_path(3, {"STATE_DIRECTORY": "/var/lib/companion"}).name == "peers-3.json"


def test_a_restarted_core_avoids_a_silent_neighbour_it_remembers() -> None:
    """Before the restart the truck saw neighbour 4 at (-5, 1.5), beside it on the ring's rear;
    4 then fell silent. The restarted core given the saved rows pushes away from (-5, 1.5);
    one without them does not know 4 is there."""
    params = UgvCoreParams(sysid=ME, leader_sysid=LEADER, peer_memory_s=30.0)
    before = UgvCore(params)
    leader = {LEADER: peer(LEADER, 0.0, 0.0, 0.0)}
    here = own_state(-7.0, 0.0, 0.0)
    before.step(0.0, here, {**leader, SILENT: peer(SILENT, -5.0, 1.5, 0.0)}, _target(0.0))
    rows = before.remembered_peers(2.0)
    assert [r[0] for r in rows] == [SILENT] and rows[0][4] == 2.0
    restarted, forgetful = UgvCore(params), UgvCore(params)
    restarted.restore_peers(50.0, [(s, x, y, a, age + 3.0) for s, x, y, a, age in rows])
    a = restarted.step(50.0, here, leader, _target(50.0)).field_vector
    b = forgetful.step(50.0, here, leader, _target(50.0)).field_vector
    away = (-7.0 - -5.0, 0.0 - 1.5)
    assert (a[0] - b[0]) * away[0] + (a[1] - b[1]) * away[1] > 0.1
    restarted.restore_peers(51.0, [(ME, 0.0, 0.0, 0.0, 0.0)])   # never itself
    assert ME not in dict((r[0], r) for r in restarted.remembered_peers(51.0))
