"""Fuzzing a running ``companion ugv``: garbage on both links is dropped and counted.

Real processes as in test_bus_injection.py. Once the truck follows the genuine leader, 110,000
datagrams go to the daemon's bus port and to its vehicle link's port (its ``udpout`` socket, found
through /proc) over 32 s: valid frames with flipped bytes, truncated frames, oversized datagrams,
random garbage, frames with a wrong CRC, well-formed frames of unknown message ids, valid but
unsigned frames, frames signed with a wrong key, and several frames glued into one datagram.
Meanwhile the genuine leader moves 12 m. Checks: the loop keeps its 20 Hz (steps between the
daemon's counter logs), RSS grows by less than 10 MB after the first 10 s of fuzz, the truck
follows the leader, the daemon exits 0 on SIGTERM, and the counters show the garbage dropped:
on the bus by kind; on the vehicle link none at all (the link's socket is connected to the
autopilot, so the kernel drops the fuzzer's datagrams before they are queued; the vehicle link's
parser is fuzzed in tests/link/test_link_robustness.py).
"""

from __future__ import annotations

import random
import struct
import time
from pathlib import Path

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

TOTAL = 110_000
FUZZ_S = 32.0
RSS_GROWTH_KIB = 10 * 1024
LOOP_HZ = 20.0


def _frames_for_vehicle_port() -> list[bytes]:
    """Valid unsigned telemetry from a system that is not the truck's autopilot (id 2)."""
    mav = CompanionMAVLink(None, srcSystem=77, srcComponent=1)
    msgs = [
        mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_GROUND_ROVER,
                                          mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA, 129, 0, 4, 3),
        mavlink.MAVLink_global_position_int_message(1000, 473977420, 85455940, 488000, 0,
                                                    100, 0, 0, 9000),
        mavlink.MAVLink_attitude_message(1000, 0.1, 0.0, 1.0, 0.0, 0.0, 0.0),
        mavlink.MAVLink_gps_raw_int_message(1000, 3, 473977420, 85455940, 488000, 100, 100,
                                            0, 0, 10),
        mavlink.MAVLink_sys_status_message(0, 0, 0, 500, 12000, -1, 90, 0, 0, 0, 0, 0, 0),
    ]
    return [bytes(m.pack(mav)) for m in msgs]


def _unknown_id_frame(rng: random.Random) -> bytes:
    """A well-formed MAVLink 2 frame of a message id outside the dialect (CRC over a made-up
    CRC extra, so only the id makes it unknown)."""
    from pymavlink.generator.mavcrc import x25crc

    msgid = rng.choice([12345, 40000, 46099, 60001, 250_000])
    payload = bytes(rng.getrandbits(8) for _ in range(rng.randint(1, 40)))
    header = struct.pack("<BBBBBBBHB", 0xFD, len(payload), 0, 0, rng.randint(0, 255),
                         rng.randint(1, 254), 1, msgid & 0xFFFF, msgid >> 16)
    crc = x25crc(header[1:] + payload)
    crc.accumulate(bytes([rng.randint(0, 255)]))
    return header + payload + struct.pack("<H", crc.crc)


def _mutate(rng: random.Random, base: bytes) -> bytes:
    kind = rng.randrange(8)
    if kind == 0:  # flipped bytes
        b = bytearray(base)
        for _ in range(rng.randint(1, 4)):
            b[rng.randrange(len(b))] ^= 1 << rng.randrange(8)
        return bytes(b)
    if kind == 1:  # truncated
        return base[:rng.randrange(1, len(base))]
    if kind == 2:  # oversized
        return bytes(rng.getrandbits(8) for _ in range(16)) * rng.randint(130, 200)
    if kind == 3:  # random garbage
        return rng.randbytes(rng.randint(1, 300))
    if kind == 4:  # wrong CRC
        b = bytearray(base)
        b[-1] ^= 0xFF
        return bytes(b)
    if kind == 5:
        return _unknown_id_frame(rng)
    if kind == 6:  # several frames glued, the middle one broken
        broken = bytearray(base)
        broken[len(broken) // 2] ^= 0x55
        return base + bytes(broken) + base
    return base  # valid (unsigned, or from a foreign system on the vehicle link)


def test_fuzz_keeps_rate_memory_and_following(tmp_path: Path) -> None:
    rng = random.Random(7)
    with ugv_fleet(tmp_path, (2,)) as fleet:
        with following(fleet) as leader:
            ugv = fleet.member(2)
            assert ugv.daemon is not None
            pid = ugv.daemon.pid
            assert wait_until(lambda: latest_position(fleet, 2) is not None, 10.0, leader)
            leader.run(10.0)
            start_pos = positions_between(fleet, 2, fleet.monitor.now() - 2.0,
                                          fleet.monitor.now()).mean(axis=0)
            bus_base = (forged_frames(leader, (30.0, 0.0), 40, key=None)
                        + forged_frames(leader, (30.0, 0.0), 40, key=wrong_key()))
            veh_base = _frames_for_vehicle_port()
            targets = [(("127.0.0.1", ugv.bus_port), bus_base),
                       (("127.0.0.1", vehicle_link_port(ugv)), veh_base)]

            sent = 0
            rss0 = None
            t_start = time.monotonic()
            moved = False
            while sent < TOTAL:
                elapsed = time.monotonic() - t_start
                burst = min(TOTAL - sent, max(0, int(TOTAL * elapsed / FUZZ_S) - sent))
                for _ in range(burst):
                    addr, pool = targets[sent % 2]
                    leader.sock.sendto(_mutate(rng, rng.choice(pool)), addr)
                    sent += 1
                if rss0 is None and elapsed >= 10.0:
                    rss0 = rss_kib(pid)
                if not moved and elapsed >= FUZZ_S / 3:
                    leader.position[0] += 12.0
                    moved = True
                leader.step()
                time.sleep(0.005)
                assert time.monotonic() - t_start < FUZZ_S + 30.0, "fuzzing fell behind"
            fuzz_s = time.monotonic() - t_start
            leader.run(3.0)
            rss1 = rss_kib(pid)
            end_pos = positions_between(fleet, 2, fleet.monitor.now() - 2.0,
                                        fleet.monitor.now()).mean(axis=0)
            assert ugv.daemon.alive()
        print(f"fuzz: {sent} datagrams in {fuzz_s:.1f} s, RSS {rss0} -> {rss1} KiB, "
              f"moved {end_pos[0] - start_pos[0]:.1f} m")
        assert sent >= 100_000 and fuzz_s <= FUZZ_S + 10.0, (sent, fuzz_s)
        assert rss0 is not None and rss1 - rss0 < RSS_GROWTH_KIB, (rss0, rss1)
        assert end_pos[0] - start_pos[0] > 6.0, (start_pos, end_pos)
        assert exit_statuses(fleet) == {2: 0}
        events = counters_events(fleet, ugv)
        periodic = [e for e in events[:-1] if e["ts"] >= events[0]["ts"]]
        rates = [(b["steps"] - a["steps"]) / (b["ts"] - a["ts"])
                 for a, b in zip(periodic, periodic[1:], strict=False)]
        assert len(rates) >= 3 and min(rates) >= 0.95 * LOOP_HZ, rates
        final = events[-1]
        print(f"fuzz: loop rates {[round(r, 2) for r in rates]}, counters {final}")
        assert final["step_errors"] == 0, final
        bus_drops = sum(final[f"link_{k}"] for k in ("garbage", "malformed", "truncated",
                                                     "oversized", "unknown", "unsigned",
                                                     "bad_signature", "discarded"))
        assert bus_drops >= TOTAL // 2 * 0.8, final
        assert final["vehicle_foreign"] == 0 and final["vehicle_received"] > 0, final
        assert final["link_oversized"] > 0 and final["link_unknown"] > 0, final
        assert final["link_unsigned"] > 0 and final["link_bad_signature"] > 0, final
