"""companion.uav.closing: no neighbour closed on faster than the pair can brake from."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.uav.closing import limit_closing

D_MIN = 3.0
DECEL = 1.5


def test_two_head_on_take_half_the_excess_each_and_then_close_at_the_braking_speed():
    """5 m apart, 2 m/s each toward the other: 4 m/s closing where sqrt(2 * 1.5 * 2) = 2.45 m/s
    lets the pair stop at 3 m. Each takes half of the 1.55 m/s excess."""
    allowed = math.sqrt(2 * DECEL * (5.0 - D_MIN))
    me = limit_closing(np.array([2.0, 0.0]), np.zeros(2), np.array([[5.0, 0.0]]),
                       np.array([[-2.0, 0.0]]), D_MIN, DECEL)
    other = limit_closing(np.array([-2.0, 0.0]), np.array([5.0, 0.0]), np.array([[0.0, 0.0]]),
                          np.array([[2.0, 0.0]]), D_MIN, DECEL)
    assert me == pytest.approx([2.0 - (4.0 - allowed) / 2, 0.0])
    assert me[0] - other[0] == pytest.approx(allowed)


def test_only_the_component_toward_the_neighbour_is_cut():
    """A neighbour 4 m north, standing: flying north-east at 2 m/s per axis closes at 2 m/s
    against sqrt(2 * 1.5 * 1) = 1.73 m/s; the east component is kept."""
    v = limit_closing(np.array([2.0, 2.0]), np.zeros(2), np.array([[0.0, 4.0]]),
                      np.zeros((1, 2)), D_MIN, DECEL)
    assert v[0] == 2.0
    assert v[1] == pytest.approx(2.0 - (2.0 - math.sqrt(3.0)) / 2)


@pytest.mark.parametrize(("peer", "peer_v"), [
    ((5.0, 0.0), (2.5, 0.0)),     # moving away faster than this UAV follows
    ((0.0, 5.0), (0.0, 0.0)),     # abeam: this UAV flies past it, not at it
    ((20.0, 0.0), (-2.0, 0.0)),   # far: 4 m/s closing is within sqrt(2 * 1.5 * 17)
    ((-4.0, 0.0), (0.0, 0.0)),    # behind
])
def test_a_setpoint_that_does_not_close_too_fast_is_left_alone(peer, peer_v):
    v = limit_closing(np.array([2.0, 0.0]), np.zeros(2), np.array([peer]), np.array([peer_v]),
                      D_MIN, DECEL)
    assert v.tolist() == [2.0, 0.0]


def test_inside_the_radius_nothing_may_close_and_no_neighbours_change_nothing():
    v = limit_closing(np.array([1.0, 0.0]), np.zeros(2), np.array([[2.0, 0.0]]),
                      np.zeros((1, 2)), D_MIN, DECEL)
    assert v.tolist() == [0.5, 0.0]  # half of the 1 m/s closing; the neighbour takes the rest
    empty = limit_closing(np.array([1.0, 2.0]), np.zeros(2), np.zeros((0, 2)),
                          np.zeros((0, 2)), D_MIN, DECEL)
    assert empty.tolist() == [1.0, 2.0]
    with pytest.raises(ValueError):
        limit_closing(np.zeros(2), np.zeros(2), np.zeros((0, 2)), np.zeros((0, 2)), D_MIN, 0.0)
