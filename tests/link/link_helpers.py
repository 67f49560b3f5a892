"""Shared helpers of the link tests."""

from __future__ import annotations

import time

import numpy as np

from companion.link.dialect import hybridswarm as mavlink
from companion.link.geo import GeoFrame

ORIGIN = GeoFrame(47.397742, 8.545594, 488.0)


def formation_message(**overrides: float) -> mavlink.MAVLink_formation_message:
    fields = dict(
        time_boot_ms=1234,
        leader_sysid=1,
        seq=7,
        lat=473977420,
        lon=85455940,
        alt=488000,
        heading=0.75,
        r_star=7.0,
        gamma=0.5,
        dr_in=3.0,
        dr_out=4.0,
        dr_avoid=5.0,
        kappa=1.0,
        eps=0.1,
        tangential=mavlink.HYBRIDSWARM_TANGENTIAL_CW,
        v_east=1.5,
        v_north=-0.25,
        flags=mavlink.HYBRIDSWARM_FORMATION_FLAGS_VELOCITY_VALID,
    )
    fields.update(overrides)
    return mavlink.MAVLink_formation_message(**fields)


class Params:
    """Duck-typed FormationParams (Table 1)."""

    r_star = 7.0
    gamma = 0.5
    dr_in = 3.0
    dr_out = 4.0
    dr_avoid = 5.0
    kappa = 1.0
    eps = 0.1


def assert_formation_equal(got: object, want: object) -> None:
    for name in want.get_fieldnames():
        a, b = getattr(got, name), getattr(want, name)
        if isinstance(b, float):
            assert np.float32(a) == np.float32(b), name
        else:
            assert a == b, name


def heartbeat_frame(sysid: int = 1) -> bytes:
    """The bytes of an autopilot's HEARTBEAT from ``sysid`` (component 1, unsigned)."""
    msg = mavlink.MAVLink_heartbeat_message(10, 3, 0, 0, 4, 3)
    return bytes(msg.pack(mavlink.MAVLink(None, srcSystem=sysid, srcComponent=1)))


def poll_for(endpoint, seconds: float) -> list:
    """Every message ``endpoint.poll()`` gives over ``seconds`` of wall time, polled at 100 Hz."""
    got: list = []
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        got.extend(endpoint.poll())
        time.sleep(0.01)
    return got
