"""Who sends what to a socket: datagrams, delivered messages and rejections per sender address.

A flood or an attack on the field bus shows in the counters by kind (:class:`LinkStats`); this
says from where. :class:`SourceTally` keeps one row per sender address up to ``max_sources``
addresses (a spoofing flood of random source addresses cannot grow it); datagrams from any further
address share the row :data:`OTHER`.
"""

from __future__ import annotations

from dataclasses import dataclass

#: the row of every sender beyond the tally's capacity
OTHER = "other"


@dataclass(slots=True)
class SourceRow:
    """What one sender address sent: datagrams, messages delivered from them, drops counted."""

    datagrams: int = 0
    delivered: int = 0
    rejected: int = 0


class SourceTally:
    """Bounded per-address accounting of one socket's input."""

    def __init__(self, max_sources: int = 64) -> None:
        if max_sources < 1:
            raise ValueError(f"max_sources must be at least 1, got {max_sources}")
        self.max_sources = max_sources
        self.rows: dict[str, SourceRow] = {}

    def add(self, address: tuple[str, int], delivered: int, rejected: int) -> None:
        """One datagram from ``address`` gave ``delivered`` messages and ``rejected`` drops."""
        key = f"{address[0]}:{address[1]}"
        row = self.rows.get(key)
        if row is None:
            if len(self.rows) >= self.max_sources - 1:
                key = OTHER
            row = self.rows.setdefault(key, SourceRow())
        row.datagrams += 1
        row.delivered += delivered
        row.rejected += rejected

    def worst(self, count: int = 3) -> list[dict[str, int | str]]:
        """The ``count`` senders with the most rejections (those with any), most first."""
        rows = sorted(((r.rejected, key, r) for key, r in self.rows.items() if r.rejected),
                      key=lambda t: (-t[0], t[1]))
        return [{"source": key, "datagrams": r.datagrams, "delivered": r.delivered,
                 "rejected": r.rejected} for _, key, r in rows[:count]]
