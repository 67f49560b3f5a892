"""Hover controller: heading-aligned local frame and output signs (paper section 3)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from uav_helpers import RULES, state

from companion.angles import wrap_pi
from companion.config.rule_base import load_hover_controller
from companion.uav.hover import HoverTarget, local_errors, vec3

HC = load_hover_controller(RULES)


def test_local_frame():
    # Facing north (heading pi/2): a target to the east is to the right.
    e = local_errors(state(heading=math.pi / 2, vx=1.0, ay=2.0, roll=0.1, pitch=-0.2),
                     HoverTarget(3.0, 1.0, 5.0, math.pi))
    assert (e.forward, e.right, e.up) == pytest.approx((1.0, 3.0, 5.0))
    assert (e.v_forward, e.v_right) == pytest.approx((0.0, 1.0))
    assert (e.a_forward, e.a_right) == pytest.approx((2.0, 0.0))
    assert (e.tilt_right, e.tilt_forward) == (0.1, 0.2)
    assert e.heading == pytest.approx(math.pi / 2)


def test_signs():
    at_target = HC.command(state(), HoverTarget(0, 0, 0, 0))
    assert (at_target.roll, at_target.pitch, at_target.collective, at_target.yaw) == (0, 0, 0, 0)
    ahead = HC.command(state(heading=0.0), HoverTarget(4.0, 0, 0, 0))     # east = forward
    assert ahead.pitch > 0 and ahead.roll == pytest.approx(0.0)
    right = HC.command(state(heading=0.0), HoverTarget(0, -4.0, 0, 0))    # south = right
    assert right.roll > 0 and right.pitch == pytest.approx(0.0)
    up = HC.command(state(), HoverTarget(0, 0, 3.0, 0))
    assert up.collective > 0
    left_turn = HC.command(state(heading=0.0), HoverTarget(0, 0, 0, 0.5))   # CCW target
    assert left_turn.yaw < 0                                               # nose left
    nose_down = HC.command(state(pitch=-0.2), HoverTarget(0, 0, 0, 0))     # tilted forward
    assert nose_down.pitch < 0
    rolled = HC.command(state(roll=0.2), HoverTarget(0, 0, 0, 0))
    assert rolled.roll < 0


def test_heading_error_wraps():
    assert wrap_pi(3 * math.pi / 2) == pytest.approx(-math.pi / 2)
    a = HC.command(state(heading=3.0), HoverTarget(0, 0, 0, -3.0))   # 0.28 rad CCW, not 6 CW
    assert a.yaw < 0


@settings(max_examples=60, deadline=None)
@given(st.floats(-math.pi, math.pi), st.lists(st.floats(-20, 20), min_size=6, max_size=6))
def test_rotation_invariance_and_range(rot, vals):
    x, y, z, vx, vy, vz = vals
    c, s = math.cos(rot), math.sin(rot)
    a = HC.command(state(x=x, y=y, z=z, vx=vx, vy=vy, vz=vz, heading=0.3),
                   HoverTarget(1.0, 2.0, 3.0, 0.5))
    rx, ry = c * x - s * y, s * x + c * y
    rvx, rvy = c * vx - s * vy, s * vx + c * vy
    tx, ty = c * 1.0 - s * 2.0, s * 1.0 + c * 2.0
    b = HC.command(state(x=rx, y=ry, z=z, vx=rvx, vy=rvy, vz=vz, heading=0.3 + rot),
                   HoverTarget(tx, ty, 3.0, 0.5 + rot))
    np.testing.assert_allclose([a.roll, a.pitch, a.collective, a.yaw],
                               [b.roll, b.pitch, b.collective, b.yaw], atol=1e-9)
    assert all(abs(v) <= 1 for v in (a.roll, a.pitch, a.collective, a.yaw))


def test_vec3_and_the_integrator_shift():
    assert vec3(np.array([1.0, 2.0, 3.0])) == (1.0, 2.0, 3.0)
    assert vec3([np.float64(1.5), 2, 3]) == (1.5, 2.0, 3.0)
    s = state(heading=0.4, x=1.0, y=-2.0, z=0.5)
    t = HoverTarget(3.0, 1.0, 5.0, 0.0)
    plain, shifted = local_errors(s, t), local_errors(s, t, (0.5, -1.0, 0.25))
    moved = local_errors(s, HoverTarget(3.5, 0.0, 5.25, 0.0))   # the shift = a moved target
    np.testing.assert_allclose([shifted.forward, shifted.right, shifted.up],
                               [moved.forward, moved.right, moved.up], atol=1e-12)
    assert shifted[3:] == plain[3:]
