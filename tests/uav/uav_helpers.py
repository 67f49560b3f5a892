"""Shared fixtures for the UAV tests."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from companion.config.rule_base import load_hover_controller
from companion.state import VehicleState
from companion.uav.core import AirframeParams, UavCore
from companion.uav.flight import FlightParams

RULES = Path(__file__).resolve().parents[2] / "configs" / "fuzzy" / "maxi-joker.yaml"

AIRFRAME = {
    "swash_servos": [{"min": 1000, "neutral": 1533, "max": 2000},
                     {"min": 1000, "neutral": 1530, "max": 2000, "reversed": True},
                     {"min": 1000, "neutral": 1536, "max": 2000}],
    "tail_servo": {"min": 1000, "neutral": 1500, "max": 2000},
    "throttle_servo": {"min": 1000, "neutral": 1000, "max": 2000},
    "throttle": {"idle_us": 1000, "flight_us": 1750, "spool_up_s": 10.0, "spool_down_s": 5.0},
}


def state(x=0.0, y=0.0, z=0.0, vx=0.0, vy=0.0, vz=0.0, heading=0.0, roll=0.0, pitch=0.0,
          ax=0.0, ay=0.0, az=0.0, valid=True, t=0.0) -> VehicleState:
    return VehicleState(time=t, position=np.array([x, y, z]), velocity=np.array([vx, vy, vz]),
                        acceleration=np.array([ax, ay, az]), heading=heading, roll=roll,
                        pitch=pitch, valid=valid)


def make_core(**flight) -> UavCore:
    return UavCore(AirframeParams.from_mapping(AIRFRAME), FlightParams(**flight),
                   load_hover_controller(RULES))
