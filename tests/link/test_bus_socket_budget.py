"""The field-bus socket under a flood: each poll stops at its time budget or datagram
cap and says so, the kernel's drops on a full buffer are counted, and the senders are tallied.
Real sockets on loopback; no timing is asserted (the cost is in benchmarks/fieldbus.py)."""

from __future__ import annotations

import socket
import time

import pytest
from link_helpers import formation_message

from companion.link.dialect import hybridswarm as mavlink
from companion.link.transport import BusSocket

pytestmark = pytest.mark.realtime  # a poll's 10 ms budget and kernel drops on real sockets


def _frame(seq: int) -> bytes:
    return bytes(formation_message(seq=seq).pack(mavlink.MAVLink(None, 1, 191)))


def test_a_poll_stops_at_its_budget_and_counts_the_saturation() -> None:
    rx = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191, poll_budget_s=1e-9)
    tx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        for k in range(5):
            tx.sendto(_frame(k), rx.address)
        time.sleep(0.05)
        seqs = []
        for _ in range(5):
            got = rx.poll()
            assert len(got) == 1
            seqs.append(got[0].seq)
        assert seqs == [0, 1, 2, 3, 4]
        assert rx.stats.saturated_polls == 5
        assert rx.poll() == [] and rx.stats.saturated_polls == 5
    finally:
        rx.close()
        tx.close()


def test_kernel_drops_on_a_full_buffer_are_counted_and_senders_tallied() -> None:
    rx = BusSocket(("127.0.0.1", 0), [], sysid=2, compid=191)
    good = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    flood = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        good.sendto(_frame(1), rx.address)
        junk = b"\x55" * 2000
        for _ in range(6000):                    # 12 MB: more than the socket's buffer holds
            flood.sendto(junk, rx.address)
        good.sendto(_frame(2), rx.address)
        while rx.poll() or rx.stats.saturated_polls and _pending(rx):
            pass
        stats = rx.stats
        assert stats.kernel_dropped > 0, stats
        read = stats.garbage
        # each datagram read carries the drop count at its arrival: every one is accounted for
        assert 6000 * 0.9 < read + stats.kernel_dropped <= 6000, stats
        worst = rx.sources.worst()
        assert worst[0]["source"] == f"127.0.0.1:{flood.getsockname()[1]}"
        assert worst[0]["rejected"] == read
        assert rx.sources.rows[f"127.0.0.1:{good.getsockname()[1]}"].delivered >= 1
    finally:
        for s in (rx, good, flood):
            s.close()


def _pending(rx: BusSocket) -> bool:
    try:
        rx.sock.recv(1, socket.MSG_PEEK)
    except BlockingIOError:
        return False
    return True
