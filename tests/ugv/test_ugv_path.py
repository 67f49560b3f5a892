"""Polyline: arc length, projection (with a progress window), headings."""

from __future__ import annotations

import math

import numpy as np
import pytest

from companion.ugv.path import Polyline


def test_arc_length_points_and_headings():
    road = Polyline(np.array([[0.0, 0.0], [10.0, 0.0], [10.0, 0.0], [10.0, 5.0]]))
    assert road.length == pytest.approx(15.0)
    assert road.point_at(12.0) == pytest.approx([10.0, 2.0])
    assert road.point_at(-3.0) == pytest.approx([0.0, 0.0])
    assert road.point_at(99.0) == pytest.approx([10.0, 5.0])
    assert road.heading_at(3.0) == pytest.approx(0.0)
    assert road.heading_at(12.0) == pytest.approx(math.pi / 2)


def test_projection_and_window_keep_progress_on_a_hairpin():
    road = Polyline(np.array([[0.0, 0.0], [20.0, 0.0], [20.0, 2.0], [0.0, 2.0]]))
    assert road.project(np.array([5.0, 1.2])) == pytest.approx(42.0 - 5.0)  # the return leg
    assert road.project(np.array([5.0, 1.2]), s_min=3.0, window=6.0) == pytest.approx(5.0)


def test_needs_two_distinct_points():
    with pytest.raises(ValueError):
        Polyline(np.array([[1.0, 1.0], [1.0, 1.0]]))
    with pytest.raises(ValueError):
        Polyline(np.array([1.0, 2.0]))
