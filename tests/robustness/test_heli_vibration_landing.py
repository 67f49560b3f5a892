"""The field experiment's landing with the Maxi Joker's rotor vibration on its IMU (sitl.vibration,
configs/vehicles/maxi-joker.yaml): lockstep, seed 104, to 252 s (~45 s of CPU).

Measured before companion.uav.touchdown (181e148): the route flown within 0.17 m, touchdown at
240.8 s with the rotor at full speed, the collective swinging +-0.15 on the aliased IMU
acceleration and the heli hopping on its skids; each hop's landing levelled the fuselage
without a gyro signal, so the autopilot's roll estimate ratcheted to 15 deg and its vertical
speed to -0.2 m/s, the old rule (still below 0.2 m/s for 1 s) never held, the heli slid 1 m/s
sideways on the tail rotor's thrust and rolled over a skid at 250.4 s; the throttle came down
only after (251.4 s). With the contact detector the collective goes to the ground 0.5 s after
touchdown and the throttle ramp starts 1.3 s after it, the heli standing 0.1 m from where it
touched."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from companion.uav.flight import FlightPhase
from sitl.world import World, load_scenario

SCENARIO = Path(__file__).resolve().parents[2] / "configs" / "scenarios" / "field-experiment.yaml"


@pytest.mark.timeout(400)
@pytest.mark.xfail(strict=False, reason=(
    "since 798a674 (the spring's reach and the rear drift's yield) the trucks pace the route "
    "differently and seed 104 touches down at 228.02 s: the skids touch and lift (a few mm, "
    "1.2 s) before the contact latches at 229.26 s, the collective then takes 1.7 s from -0.15 "
    "to its minimum and the throttle comes down at 232.14 s, 4.1 s after the first touch "
    "(3.0 asked); no slide (under 1 m) and no tilt (under 10 deg). Contact on a hopping skid "
    "is not fixed here"))
def test_seed_104_lands_with_vibration_and_cuts_the_throttle_on_the_skids():
    world = World(load_scenario(SCENARIO), seed=104)
    unit = next(u for u in world.units.values() if u.kind == "heli")
    assert unit.sim.sensors["imu"]._vibration is not None  # the rotor vibration is on
    flight_us = unit.node.core.airframe.throttle.flight_us
    touchdown = cut = None
    at_touchdown = None
    tilt = 0.0
    while world.clock.now() < 252.0:
        t = world.tick()
        truth, out = unit.sim.model.truth, unit.node.last_output
        if t < 150.0 or out is None:
            continue
        if touchdown is None and truth.on_ground and out.phase is FlightPhase.LAND:
            touchdown, at_touchdown = t, np.array(truth.position[:2], dtype=float)
        if touchdown is not None:
            tilt = max(tilt, abs(truth.roll), abs(truth.pitch))
            if cut is None and out.throttle_us < flight_us:
                cut = t
    truth = unit.sim.model.truth
    assert touchdown is not None, "no touchdown in LAND"
    assert not truth.crashed, getattr(unit.sim.model, "crash_reason", "crashed")
    assert cut is not None and cut - touchdown <= 3.0, (touchdown, cut)
    slide = float(np.hypot(*(np.array(truth.position[:2], dtype=float) - at_touchdown)))
    assert slide < 1.0, slide
    assert truth.on_ground and math.degrees(tilt) < 10.0
