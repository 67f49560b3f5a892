"""The helicopter's passthrough autopilot in lockstep: idle throttle while disarmed, arming
checks, override timeout, crash handling."""

from __future__ import annotations

import numpy as np
from ap_helpers import Rig
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair
from sitl.model_params import HeliParams
from sitl.truth import Truth

HOVERISH = {1: 1533, 2: 1533, 3: 1533, 4: 1500, 8: 1900}


def test_heartbeat_is_an_ardupilot_helicopter_in_stabilize():
    rig = Rig("heli")
    rig.run(1.1)
    _, hb = rig.gcs.of_type("HEARTBEAT")[-1]
    assert hb.type == mavlink.MAV_TYPE_HELICOPTER
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA and hb.custom_mode == 0
    rig.set_mode(1)
    rig.set_mode(4)  # GUIDED: not implemented for the heli
    assert rig.vehicle.mode == 1
    assert rig.acks(mavlink.MAV_CMD_DO_SET_MODE) == [mavlink.MAV_RESULT_ACCEPTED,
                                                     mavlink.MAV_RESULT_FAILED]


def test_disarmed_throttle_forced_to_idle_and_servos_pass_through():
    rig = Rig("heli")
    rig.run(2.0, every=lambda t: rig.gcs.override(1, {**HOVERISH, 8: 2000}), period=0.1)
    assert rig.vehicle.outputs[8] == 1000
    assert rig.model.truth.rotor_rpm == 0.0
    assert [rig.vehicle.outputs[c] for c in (1, 2, 3, 4)] == [1533, 1533, 1533, 1500]
    _, srv = rig.gcs.of_type("SERVO_OUTPUT_RAW")[-1]
    assert srv.servo8_raw == 1000 and srv.servo1_raw == 1533


def test_arming_refused_with_throttle_up_unless_forced():
    rig = Rig("heli")
    rig.run(0.3, every=lambda t: rig.gcs.override(1, {8: 1500}), period=0.1)
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1)
    rig.run(0.05)
    assert not rig.vehicle.armed
    assert rig.acks(mavlink.MAV_CMD_COMPONENT_ARM_DISARM) == [mavlink.MAV_RESULT_FAILED]
    assert any("Throttle too high" in m.text for _, m in rig.gcs.of_type("STATUSTEXT"))
    rig.gcs.command(1, mavlink.MAV_CMD_COMPONENT_ARM_DISARM, 1, 21196)
    rig.run(0.05)
    assert rig.vehicle.armed


def test_armed_throttle_spools_up_and_falls_to_failsafe_after_timeout():
    rig = Rig("heli", dt=0.005)
    rig.run(0.2, every=lambda t: rig.gcs.override(1, {**HOVERISH, 8: 1000}), period=0.1)
    rig.arm()
    rig.run(3.0, every=lambda t: rig.gcs.override(1, HOVERISH), period=0.1)
    assert rig.vehicle.outputs[8] == 1900 and rig.model.truth.rotor_rpm > 300
    rig.run(3.5)
    assert rig.vehicle.outputs[8] == 1000
    assert rig.vehicle.outputs[1] == 1500
    texts = [m.text for _, m in rig.gcs.of_type("STATUSTEXT")]
    assert "RC override timeout: throttle to failsafe" in texts


class _FakeHeli:
    """A model obeying the protocol whose truth the test controls (crash, in the air)."""

    def __init__(self) -> None:
        self.params = HeliParams()
        self.truth = Truth()
        self.pulses: list[dict[int, int]] = []

    def step(self, dt, pulses) -> None:
        self.pulses.append(dict(pulses))


def test_crash_disarms_and_is_reported_and_disarm_refused_in_air():
    a, b = memory_pair()
    model = _FakeHeli()
    v = SimVehicle(model, a, sysid=9)
    v.step(0.0)
    assert v.arm(0.0)[0]
    model.truth.on_ground = False
    model.truth.position = np.array([0.0, 0.0, 5.0])
    assert not v.disarm(0.1)[0] and v.armed
    v.step(0.2)
    model.truth.crashed = True
    model.truth.on_ground = True
    v.step(0.3)
    assert not v.armed and v.crashed
    texts = [t for _, _, t in v.statustexts]
    assert "Crash: Disarming" in texts and "Disarm refused: in the air" in texts
    assert not v.arm(0.4)[0]
    assert model.pulses[-1][8] == 1000
    assert b.recv_bytes()
