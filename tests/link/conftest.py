"""Fixtures of the link tests."""

from __future__ import annotations

import socket

import pytest


@pytest.fixture
def sockets():
    """A maker of UDP sockets bound to a free loopback port (1 s timeout), closed after."""
    made: list[socket.socket] = []

    def new() -> socket.socket:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(("127.0.0.1", 0))
        s.settimeout(1.0)
        made.append(s)
        return s

    yield new
    for s in made:
        s.close()
