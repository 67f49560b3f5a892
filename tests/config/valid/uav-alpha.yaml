# An alpha UAV: defaults for servos and swash, rule bases from configs/fuzzy.
kind: uav
role: alpha
vehicle: {sysid: 11, name: alpha-heli}
field:
  origin: {lat: 47.4, lon: 8.5, alt: 500}
links:
  vehicle:
    connection: udpin:0.0.0.0:14611
  bus:
    bind: 0.0.0.0:14600
    send_to: [192.168.10.255:14600]
throttle: {flight: 1750}
rule_bases:
  roll_pitch: ../../../configs/fuzzy/maxi-joker.yaml
  collective: ../../../configs/fuzzy/maxi-joker.yaml
  yaw: ../../../configs/fuzzy/maxi-joker.yaml
flight_plan:
  takeoff_altitude_m: 4
  waypoints: [[0, 0, 4], [10, 5, 6]]
formation: {file: formation.yaml}
