# The field experiment's route (configs/scenarios/field-experiment.yaml) flown by the UAV alpha
# alone: spool-up, take-off to 10 m, seven waypoints at 1.5 m/s cruise over about 260 m, land.
# No trucks, so nothing paces or holds the route: what is judged is the helicopter and its
# controllers. The heli-mismatch campaign (configs/campaigns/heli-mismatch.yaml) flies it with
# the vehicle model off the companion's nominal configuration, the companion's unchanged.
kind: scenario
name: heli-route
description: the UAV alpha alone on the field experiment's route, judged on truth
duration_s: 300
seed: 7
physics_hz: 200
tick_hz: 50
record_hz: 10

vehicles:
  - config: ../fleet/uav-1.yaml
    model: ../vehicles/maxi-joker.yaml
    start: [0, 0]
    heading_deg: 0
    flight_plan:
      takeoff_altitude_m: 10
      waypoints:
        - [95, 0, 10]
        - [112, 5, 10]
        - [120, 20, 10]
        - [120, 60, 10]
        - [112, 75, 10]
        - [95, 80, 10]
        - [40, 80, 10]
      acceptance_radius_m: 2.0
      hold_s: 0.0
      cruise_speed_mps: 1.5
      land: true

# Still air; the campaign's wind variants set the world's field (docs/environment.md).
wind:
  mean_enu_mps: [0.0, 0.0, 0.0]
  gust_std_mps: [0.0, 0.0, 0.0]

# An RTK receiver, as in the field experiment: a truth-judged 2.5 m waypoint is out of reach of
# a standard receiver's own error (2.5 m CEP), and this scenario judges the flight.
overrides:
  - {role: alpha, set: {sensors.gps.class: rtk}}

expect:
  - {metric: waypoint_miss_m, op: "<=", value: 2.5, name: UAV within 2.5 m of each waypoint (truth)}
  - {metric: landed, op: "==", value: true, name: UAV lands within the run (true height; a crash is no landing)}
