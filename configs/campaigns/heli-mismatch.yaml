# The helicopter flown off the companion's nominal configuration: the vehicle model changes,
# the companion's files (configs/fleet/uav-1.yaml, configs/fuzzy/maxi-joker.yaml) stay as they
# are, trimmed for the nominal Maxi Joker (5 deg hover collective, 9 kg, sea level). One
# mismatch per variant (and one combined), each on the same 5 seeds, on the field experiment's
# route flown alone (configs/scenarios/heli-route.yaml): within 2.5 m of each waypoint on truth,
# landed, no crash. `sitl sweep configs/campaigns/heli-mismatch.yaml` (docs/robustness.md).
# Model fields: sitl/vehicle_params.py (HeliParams), the physics sitl/heli.py ("Off-nominal").
kind: campaign
name: heli-mismatch
description: the UAV alone on the field experiment's route, its model off the nominal one
scenario: ../scenarios/heli-route.yaml
seeds: {first: 101, count: 5}

vary:
  - name: baseline

  # Blade pitch rigged a degree off the 5-degree trim the servos' neutral assumes.
  - grid: {"alpha:params.hover_collective_deg": [4.0, 6.0]}

  # Take-off mass +-15 % (a payload, a heavier or lighter battery) of the 9 kg nominal.
  - grid: {"alpha:params.payload_kg": [-1.35, 1.35]}

  # Density altitude 1000 m and 2000 m (ISA: 0.907 and 0.822 of sea-level density).
  - grid: {"alpha:params.density_altitude_m": [1000.0, 2000.0]}

  # The head's phase angle set 30 degrees off either way.
  - grid: {"alpha:params.cyclic_phase_deg": [-30.0, 30.0]}

  # Slow servos: 100 ms instead of 30 ms.
  - grid: {"alpha:params.servo_delay_s": [0.1]}

  # The centre of gravity 4 cm forward and 2 cm right of the shaft, and the other way.
  - grid: {"alpha:params.cg_offset_m": [[0.04, 0.02], [-0.04, -0.02]]}

  # Wind at the heli's 10 m: 3 m/s and 5 m/s from the west with von Karman gusts.
  - name: wind=3
    set:
      wind: {mean_enu_mps: [3.0, 0.0, 0.0], gust_std_mps: [0.6, 0.6, 0.3], gust_length_m: [65, 65, 10]}
  - name: wind=5
    set:
      wind: {mean_enu_mps: [5.0, 0.0, 0.0], gust_std_mps: [1.0, 1.0, 0.5], gust_length_m: [65, 65, 10]}

  # Heavy and high together: +15 % mass at 2000 m (needs ~6.5 deg against the 5-degree trim).
  - name: heavy-high
    overrides:
      - {role: alpha, set: {params.payload_kg: 1.35, params.density_altitude_m: 2000.0}}

expect:
  - {metric: pass_rate, op: ">=", value: 0.95, per: campaign,
     name: "95 % of all runs: route within 2.5 m, landed, no crash"}
