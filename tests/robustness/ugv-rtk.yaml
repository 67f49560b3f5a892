# Three trucks beside the hovering helicopter, one with an RTK receiver (centimetres) and two
# with the E-Maxx's standard receiver (metres of slow error, most of it shared with the
# helicopter's, none with the RTK truck's): their estimates are apart by about the standard
# receiver's whole error (tests/robustness/test_ugv_followers.py, issue 14 mechanism 5).
kind: scenario
name: ugv-rtk
description: UAV alpha hovering + an RTK and a standard UGV beta (tests/robustness)
duration_s: 90
seed: 1
physics_hz: 200
tick_hz: 50
record_hz: 10

vehicles:
  - config: ../../configs/fleet/uav-1.yaml
    model: ../../configs/vehicles/maxi-joker.yaml
    start: [0, 0]
    heading_deg: 0
    flight_plan:
      takeoff_altitude_m: 10
      waypoints:
        - [0, 1, 10]
      acceptance_radius_m: 2.0
      hold_s: 120.0
      land: false
  - {config: ../../configs/fleet/ugv-2.yaml, model: ../../configs/vehicles/emaxx.yaml, start: [-8, 4], heading_deg: 0}
  - {config: ../../configs/fleet/ugv-3.yaml, model: ../../configs/vehicles/emaxx.yaml, start: [-8, -4], heading_deg: 0}
  - {config: ../../configs/fleet/ugv-4.yaml, model: ../../configs/vehicles/emaxx.yaml, start: [-12, 0], heading_deg: 0}

overrides:
  - set: {sensors.gps.class: rtk}
    sysid: 2

radio:
  latency_ms: 8
  jitter_ms: 4
  loss: 0.02
  burst: {p_good_to_bad: 0.004, p_bad_to_good: 0.08, loss_in_good: 0.0, loss_in_bad: 0.95}
