"""The hover controller: errors in the heading-aligned local frame, four Sugeno FIS outputs
(paper section 3; roll/pitch 3.1, collective 3.2, yaw 3.3).

Frames (docs/contracts.md): the world is ENU, heading ``phi`` counter-clockwise from east. The
local frame is aligned with the heading: ``forward = (cos phi, sin phi, 0)``,
``right = (sin phi, -cos phi, 0)``, ``up = (0, 0, 1)``. Position errors are ``target - position``.

Attitude: ``VehicleState.roll`` / ``pitch`` are the aerospace angles (+roll = right side down,
+pitch = nose up). The roll/pitch table's angle input is the tilt toward the axis' positive
direction, so the lateral controller gets ``+roll`` and the longitudinal one ``-pitch`` (nose
down tilts forward). Acceleration is the kinematic ENU acceleration (gravity removed).

Outputs, all in [-1, 1] (:class:`HoverCommand`):

- ``roll``: the roll/pitch table on (lateral error, lateral velocity, roll, lateral accel);
  +1 = full swash tilt to the right.
- ``pitch``: the same table on (forward error, forward velocity, -pitch, forward accel);
  +1 = full swash tilt forward (nose down), the contracts' +pitch.
- ``collective``: the collective table on (altitude error, vertical velocity, vertical accel);
  0 = trimmed hover collective, +1 = maximum blade pitch.
- ``yaw``: tail command for the heading-hold gyro, +1 = full yaw rate to the right (clockwise seen
  from above, nose right, heading decreasing, +r body rate). The yaw table maps the wrapped heading
  error (counter-clockwise positive) to a counter-clockwise rate, so ``yaw = -table(error)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from companion.fuzzy.engine import SugenoFIS
from companion.fuzzy.loader import load_rule_bases
from companion.state import VehicleState

__all__ = ["HoverCommand", "HoverController", "HoverTarget", "LocalErrors",
           "kinematic_acceleration", "wrap_pi"]

GRAVITY = 9.80665


def wrap_pi(angle: float) -> float:
    """``angle`` wrapped to [-pi, pi)."""
    return (angle + math.pi) % (2.0 * math.pi) - math.pi


def kinematic_acceleration(specific_force_frd: np.ndarray, roll: float, pitch: float,
                           heading: float) -> np.ndarray:
    """ENU kinematic acceleration (gravity removed, the controllers' acceleration input) from an
    accelerometer's body FRD specific force and the attitude (aerospace roll / pitch, heading CCW
    from east): ``a_ned = R_body->ned f + (0, 0, g)``, so a vehicle at rest (f = (0, 0, -g))
    gives zero."""
    f = np.asarray(specific_force_frd, dtype=float)
    yaw = math.pi / 2.0 - heading
    cr, sr = math.cos(roll), math.sin(roll)
    cp, sp = math.cos(pitch), math.sin(pitch)
    cy, sy = math.cos(yaw), math.sin(yaw)
    n = cp * cy * f[0] + (sr * sp * cy - cr * sy) * f[1] + (cr * sp * cy + sr * sy) * f[2]
    e = cp * sy * f[0] + (sr * sp * sy + cr * cy) * f[1] + (cr * sp * sy - sr * cy) * f[2]
    d = -sp * f[0] + sr * cp * f[1] + cr * cp * f[2] + GRAVITY
    return np.array([e, n, -d])


@dataclass(frozen=True)
class HoverTarget:
    """Where to hover: ENU position (x, y, z) in metres and heading (rad, CCW from east)."""

    x: float
    y: float
    z: float
    heading: float

    @property
    def position(self) -> np.ndarray:
        return np.array([self.x, self.y, self.z])


@dataclass(frozen=True)
class HoverCommand:
    """The four controller outputs in [-1, 1] (signs in the module docstring)."""

    roll: float
    pitch: float
    collective: float
    yaw: float


@dataclass(frozen=True)
class LocalErrors:
    """Controller inputs in the heading-aligned frame."""

    forward: float          # target - position, along the nose (m)
    right: float
    up: float
    v_forward: float        # velocity (m/s)
    v_right: float
    v_up: float
    a_forward: float        # kinematic acceleration (m/s^2)
    a_right: float
    a_up: float
    tilt_forward: float     # -pitch (rad)
    tilt_right: float       # roll (rad)
    heading: float          # wrapped target - heading (rad, CCW positive)


def local_errors(state: VehicleState, target: HoverTarget) -> LocalErrors:
    c, s = math.cos(state.heading), math.sin(state.heading)
    p, v, a = state.position, state.velocity, state.acceleration
    ex, ey, ez = target.x - p[0], target.y - p[1], target.z - p[2]
    return LocalErrors(
        forward=c * ex + s * ey, right=s * ex - c * ey, up=ez,
        v_forward=c * v[0] + s * v[1], v_right=s * v[0] - c * v[1], v_up=float(v[2]),
        a_forward=c * a[0] + s * a[1], a_right=s * a[0] - c * a[1], a_up=float(a[2]),
        tilt_forward=-state.pitch, tilt_right=state.roll,
        heading=wrap_pi(target.heading - state.heading),
    )


class HoverController:
    """Four Sugeno controllers (the roll/pitch table shared by two axes, section 3)."""

    def __init__(self, roll_pitch: SugenoFIS, collective: SugenoFIS, yaw: SugenoFIS) -> None:
        for fis, k, what in ((roll_pitch, 4, "roll_pitch"), (collective, 3, "collective"),
                             (yaw, 1, "yaw")):
            if len(fis.inputs) != k:
                raise ValueError(f"{what} controller needs {k} inputs, has {len(fis.inputs)}")
        self.roll_pitch = roll_pitch
        self.collective = collective
        self.yaw = yaw

    @classmethod
    def from_rule_base(cls, path: str | Path) -> HoverController:
        """Load ``roll_pitch``, ``collective`` and ``yaw`` from one configs/fuzzy/*.yaml file."""
        bases = load_rule_bases(path)
        missing = {"roll_pitch", "collective", "yaw"} - set(bases)
        if missing:
            raise ValueError(f"{path}: missing controllers {sorted(missing)}")
        return cls(bases["roll_pitch"], bases["collective"], bases["yaw"])

    def command(self, state: VehicleState, target: HoverTarget) -> HoverCommand:
        e = local_errors(state, target)
        # Roll (lateral) and pitch (longitudinal) as one batch of the shared table.
        rp = self.roll_pitch.evaluate(np.array([
            [e.right, e.v_right, e.tilt_right, e.a_right],
            [e.forward, e.v_forward, e.tilt_forward, e.a_forward],
        ]))
        col = self.collective.evaluate(np.array([e.up, e.v_up, e.a_up]))
        yaw_ccw = self.yaw.evaluate(np.array([e.heading]))
        return HoverCommand(roll=_unit(rp[0]), pitch=_unit(rp[1]), collective=_unit(col),
                            yaw=_unit(-yaw_ccw))


def _unit(x: float) -> float:
    return min(1.0, max(-1.0, float(x)))
