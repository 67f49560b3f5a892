"""Property tests: any pulse sequence keeps the models finite and physical."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from sitl.heli import Helicopter
from sitl.model_params import load_vehicle
from sitl.rover import Rover

ROOT = Path(__file__).resolve().parents[2]
ROVER = load_vehicle(ROOT / "configs/vehicles/emaxx.yaml").params
HELI = load_vehicle(ROOT / "configs/vehicles/maxi-joker.yaml").params

pulse = st.integers(min_value=0, max_value=3000)
segment = st.tuples(st.dictionaries(st.sampled_from([1, 2, 3, 4, 8]), pulse, max_size=5),
                    st.floats(min_value=1e-4, max_value=0.05), st.integers(1, 80))


@settings(max_examples=40, deadline=None)
@given(st.lists(segment, min_size=1, max_size=25))
def test_rover_any_pulses(segments: list) -> None:
    rover = Rover(ROVER, heading=0.7)
    for pulses, dt, n in segments:
        for _ in range(n):
            rover.step(dt, pulses)
        t = rover.truth
        assert np.isfinite(t.position).all() and np.isfinite(t.acceleration).all()
        assert -ROVER.max_speed_rev_mps - 1e-9 <= t.speed <= ROVER.max_speed_fwd_mps + 1e-9
        assert abs(rover.steering_angle) <= math.radians(ROVER.max_steer_deg) + 1e-12
        # The grip limit holds on the mid-step speed; allow for the speed change within a step.
        assert abs(t.speed * t.angular_rate[2]) <= 1.1 * ROVER.lateral_accel_max_mps2


@settings(max_examples=40, deadline=None)
@given(st.lists(segment, min_size=1, max_size=25), st.booleans(), st.integers(0, 2**32 - 1))
def test_heli_any_pulses(segments: list, airborne: bool, seed: int) -> None:
    h = Helicopter(HELI, position=(0.0, 0.0, 15.0 if airborne else 0.0),
                   rotor_rpm=HELI.headspeed_rpm if airborne else 0.0,
                   rng=np.random.default_rng(seed))
    for pulses, dt, n in segments:
        for _ in range(n):
            h.step(dt, pulses)
        t = h.truth
        values = [*t.position, *t.velocity, *t.acceleration, t.roll, t.pitch, t.heading,
                  *t.angular_rate, t.rotor_rpm, h.thrust]
        assert all(math.isfinite(v) for v in values)
        assert t.position[2] >= -1e-9
        assert 0.0 <= t.rotor_rpm <= HELI.headspeed_rpm * (1 + 1e-9)
        if t.on_ground and not t.crashed:
            assert t.position[2] == 0.0 or abs(t.position[2]) < 1e-9
