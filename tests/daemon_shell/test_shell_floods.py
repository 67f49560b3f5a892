"""A flood on a link reaches the operator: one log event when it starts and one when
it is over, the field bus's worst senders, and the drop kinds in ``systemctl status``'s line."""

from __future__ import annotations

import threading
from pathlib import Path

from companion.daemons.health import FloodWatch, rejections
from companion.daemons.logs import EventLog
from companion.daemons.sdnotify import SdNotifier
from companion.daemons.shell import DaemonSpec, Shell
from companion.link.mavlink import LinkStats
from companion.link.sources import OTHER, SourceTally
from sitl.world import World, load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "field-experiment.yaml"


def _step(watch: FloodWatch, now: float, steps: int, stats: LinkStats) -> list[str]:
    return [c.event for c in watch.update(now, steps, {"bus": stats})]


def test_a_flood_starts_once_and_ends_after_a_quiet_spell() -> None:
    watch = FloodWatch(period_s=1.0, quiet_s=5.0, rejected_per_s=200.0)
    stats = LinkStats()
    assert _step(watch, 0.0, 0, stats) == []
    stats.bad_signature += 50                       # 50 a second: an attack, not a flood
    assert _step(watch, 1.0, 20, stats) == []
    stats.saturated_polls += 3                      # polls hit their budget
    changes = watch.update(2.0, 36, {"bus": stats})
    assert [c.event for c in changes] == ["bus_flood"]
    assert changes[0].fields["loop_hz"] == 16.0 and changes[0].fields["saturated_polls"] == 3
    assert watch.flooded() == ["bus"]
    stats.kernel_dropped += 400
    assert _step(watch, 3.0, 56, stats) == []       # still the same flood
    for t in range(4, 8):
        assert _step(watch, float(t), 56 + 20 * (t - 3), stats) == []
    over = watch.update(8.0, 156, {"bus": stats})
    assert [c.event for c in over] == ["bus_flood_over"]
    assert over[0].fields["duration_s"] == 1.0 and over[0].fields["rejected"] == 400
    assert watch.flooded() == []


def test_a_high_rejection_rate_alone_is_a_flood() -> None:
    watch = FloodWatch(period_s=1.0, rejected_per_s=200.0)
    stats = LinkStats()
    _step(watch, 0.0, 0, stats)
    stats.unknown += 250
    assert _step(watch, 1.0, 20, stats) == ["bus_flood"]


def test_rejections_name_the_kinds_that_happened() -> None:
    stats = LinkStats(bad_signature=12, unknown=3, received=99)
    assert rejections(stats) == "bad_signature 12, unknown 3"
    assert rejections(LinkStats(received=5)) == ""


def test_the_source_tally_is_bounded_and_ranks_by_rejections() -> None:
    tally = SourceTally(max_sources=4)
    tally.add(("10.0.0.1", 14550), delivered=3, rejected=0)
    for port in range(1000):
        tally.add(("10.9.9.9", port), delivered=0, rejected=2)
    assert len(tally.rows) == 4
    worst = tally.worst(2)
    assert worst[0]["source"] == OTHER and worst[0]["rejected"] == 2 * 998
    assert tally.rows["10.0.0.1:14550"].delivered == 3
    assert all(w["rejected"] for w in tally.worst(10))


def test_the_status_line_names_what_each_link_rejected_and_the_flood() -> None:
    """The shell around a real UgvNode of the lockstep world: garbage on its bus endpoint shows in
    ``systemctl status``'s line by kind, and a flood (a poll at its budget) as FLOOD."""
    world = World(load_scenario(SCENARIO))
    unit = world.units[2]
    spec = DaemonSpec("companion ugv", "ugv", lambda *a: None, lambda *a: {})
    shell = Shell(spec, unit.cfg, EventLog("test.floods"), SdNotifier({}), world.clock,
                  threading.Event())
    links = unit.node.links
    assert shell.status_line(unit.node, "running") == "running: 0 steps, 0 errors, 0 overruns"
    shell.watch_health(unit.node, world.tick())
    links.bus.endpoint.inject(b"noise")
    links.bus.poll(world.tick())
    links.bus.endpoint.stats.saturated_polls += 1
    shell.watch_health(unit.node, world.tick() + 1.0)
    line = shell.status_line(unit.node, "running")
    assert line == ("running: 0 steps, 0 errors, 0 overruns; bus rejected 1 (garbage 1); "
                    "FLOOD on bus"), line
