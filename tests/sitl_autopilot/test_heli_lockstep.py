"""The helicopter's autopilot in lockstep: its HEARTBEAT and modes, crash handling (the servo
passthrough, radio failsafe, RSC and arming checks: test_heli_failsafe.py)."""

from __future__ import annotations

import numpy as np
from ap_helpers import RecordingHeli, Rig
from pymavlink.dialects.v20 import ardupilotmega as mavlink

from sitl.autopilot import SimVehicle, memory_pair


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


def test_crash_disarms_and_is_reported_and_disarm_refused_in_air():
    a, b = memory_pair()
    model = RecordingHeli()
    v = SimVehicle(model, a, sysid=9)
    v.step(0.0)
    assert v.arm(0.0, force=True)[0]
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
    assert model.pulses[-1][8] == 1000  # RCIN8 passthrough, no input: the ESC stays off
    assert b.recv_bytes()
