"""A running ``companion ugv`` under a 16 Mbit/s adversarial flood: it keeps its loop and follows.

Real processes as in test_bus_injection.py. Once the truck follows the genuine leader, for
:data:`FLOOD_S` seconds the test sends 2 KB datagrams at :data:`FLOOD_BPS` to the daemon's bus
port and as many to its vehicle link's port (its ``udpout`` socket, found through /proc):

* on the bus, in turn: many short MAVLink 1 headers (2 KB of them cost 3.4 ms in pymavlink's
  byte parser and stalled the loop to 1 Hz), packed frames of unknown message ids (the ids run
  through 2^20 distinct values; two datagrams in five), frames signed with a wrong key, and
  random bytes;
* on the vehicle link: valid unsigned GLOBAL_POSITION_INT frames from a foreign port, putting
  the truck 1 km away.

Meanwhile the genuine leader moves 12 m. Checks: the loop keeps at least 18 Hz (steps between
the daemon's counter logs in windows inside the flood), commands keep flowing (the truck
follows the leader), no broadcast position comes from the foreign sender, RSS grows by at most
5 MB from the flood's start while at least 2^20 unknown ids are examined, the bus flood is
logged as such with the flooder's address, and the daemon exits 0 on SIGTERM.
"""

from __future__ import annotations

import random
import struct
import time
from pathlib import Path

import numpy as np
import pytest
from reliability_rt import (
    counters_events,
    exit_statuses,
    following,
    forged_frames,
    latest_position,
    positions_between,
    rss_kib,
    ugv_fleet,
    vehicle_link_port,
    wait_until,
    wrong_key,
)

from companion.link.dialect import hybridswarm as mavlink
from companion.link.mavlink import CompanionMAVLink

pytestmark = [pytest.mark.e2e, pytest.mark.timeout(240)]

FLOOD_BPS = 16_000_000
DATAGRAM = 2048
FLOOD_S = 24.0
MIN_LOOP_HZ = 18.0
RSS_GROWTH_KIB = 5 * 1024
DISTINCT_IDS = 1 << 20
#: unknown ids start here: above every id of the dialect (common.xml and FORMATION's 46000)
FIRST_UNKNOWN_ID = 1 << 20
#: a truck more than this from where it started has been moved by something other than the
#: leader's 12 m (the foreign GLOBAL_POSITION_INT is 1 km away)
FAR_M = 100.0


def _fill(frame: bytes) -> bytes:
    """``frame`` repeated to fill one datagram of :data:`DATAGRAM` bytes (whole frames)."""
    return frame * (DATAGRAM // len(frame))


def _mavlink1_headers() -> bytes:
    return (bytes((0xFE, 0, 0, 1, 1, 0, 0, 0)) * (DATAGRAM // 8 + 1))[:DATAGRAM]


class UnknownIds:
    """Datagrams of whole, empty MAVLink 2 frames whose ids run through :data:`DISTINCT_IDS`
    distinct values outside the dialect."""

    PER_DATAGRAM = DATAGRAM // 12

    def __init__(self) -> None:
        self.next = 0
        self.header = struct.Struct("<BBBBBBBHBH")

    def datagram(self) -> bytes:
        parts = []
        for _ in range(self.PER_DATAGRAM):
            msg_id = FIRST_UNKNOWN_ID + self.next % DISTINCT_IDS
            self.next += 1
            parts.append(self.header.pack(0xFD, 0, 0, 0, 0, 66, 1, msg_id & 0xFFFF,
                                          msg_id >> 16, 0))
        return b"".join(parts)


def _foreign_position() -> bytes:
    """An unsigned GLOBAL_POSITION_INT of the truck's own system id, about 1 km north."""
    mav = CompanionMAVLink(None, srcSystem=2, srcComponent=1)
    msg = mavlink.MAVLink_global_position_int_message(1000, 474067420, 85455940, 488000, 0,
                                                      0, 0, 0, 0)
    return bytes(msg.pack(mav))


def test_a_16_mbit_flood_on_bus_and_vehicle_link_keeps_the_loop_and_changes_nothing(
        tmp_path: Path) -> None:
    rng = random.Random(17)
    with ugv_fleet(tmp_path, (2,)) as fleet, following(fleet) as leader:
        ugv = fleet.member(2)
        assert ugv.daemon is not None
        pid = ugv.daemon.pid
        assert wait_until(lambda: latest_position(fleet, 2) is not None, 10.0, leader)
        leader.run(8.0)
        now = fleet.monitor.now()
        start_pos = positions_between(fleet, 2, now - 2.0, now).mean(axis=0)
        bad_signature = _fill(forged_frames(leader, (30.0, 0.0), 1, key=wrong_key())[0])
        unknown = UnknownIds()
        foreign = _fill(_foreign_position())
        bus = ("127.0.0.1", ugv.bus_port)
        flooder = f"127.0.0.1:{leader.sock.getsockname()[1]}"
        vehicle = ("127.0.0.1", vehicle_link_port(ugv))
        per_s = FLOOD_BPS / 8 / DATAGRAM
        rss0 = rss_kib(pid)
        t_start = time.monotonic()
        wall_from = time.time()
        flood_from = fleet.monitor.now()
        sent = moved = 0
        while (elapsed := time.monotonic() - t_start) < FLOOD_S:
            due = int(per_s * elapsed)
            while sent < due:
                kind = sent % 5
                if kind == 0:
                    data = _mavlink1_headers()
                elif kind in (1, 3):
                    data = unknown.datagram()
                elif kind == 2:
                    data = bad_signature
                else:
                    data = rng.randbytes(DATAGRAM)
                leader.sock.sendto(data, bus)
                leader.sock.sendto(foreign, vehicle)
                sent += 1
            if not moved and elapsed >= FLOOD_S / 3:
                leader.position[0] += 12.0
                moved = True
            leader.step()
            time.sleep(0.002)
        wall_to = time.time()
        rss1 = rss_kib(pid)
        leader.run(3.0)
        now = fleet.monitor.now()
        end_pos = positions_between(fleet, 2, now - 2.0, now).mean(axis=0)
        during = positions_between(fleet, 2, flood_from, now)
        assert ugv.daemon.alive()
    mbit = sent * DATAGRAM * 8 / FLOOD_S / 1e6
    print(f"flood: {sent} datagrams to each port ({mbit:.1f} Mbit/s each), RSS {rss0} -> "
          f"{rss1} KiB, moved {end_pos[0] - start_pos[0]:.1f} m")
    assert mbit >= 0.95 * FLOOD_BPS / 1e6, mbit
    assert exit_statuses(fleet) == {2: 0}
    assert end_pos[0] - start_pos[0] > 6.0, (start_pos, end_pos)
    assert len(during) > 0
    assert np.max(np.linalg.norm(during - start_pos, axis=1)) < FAR_M
    assert rss1 - rss0 <= RSS_GROWTH_KIB, (rss0, rss1)

    events = counters_events(fleet, ugv)
    final = events[-1]
    print(f"flood: counters {final}")
    assert final["step_errors"] == 0, final
    assert final["link_unknown"] >= DISTINCT_IDS, final
    assert final["link_bad_signature"] > 0 and final["link_discarded"] > 0, final
    assert final["vehicle_received"] > 0, final
    inside = [e for e in events[:-1] if wall_from <= e["ts"] <= wall_to]
    rates = [(b["steps"] - a["steps"]) / (b["ts"] - a["ts"])
             for a, b in zip(inside, inside[1:], strict=False)]
    print(f"flood: loop rates inside the flood {[round(r, 2) for r in rates]}")
    assert rates and min(rates) >= MIN_LOOP_HZ, rates
    floods = fleet.daemon_events(ugv, "bus_flood")
    assert floods, "the bus flood was not logged"
    assert floods[0]["sources"][0]["source"] == flooder, floods[0]
