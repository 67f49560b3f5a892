# tail shares channel 3 with swash3.
kind: uav
role: alpha
vehicle: {sysid: 25, name: heli}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14725
  bus:
    send_to: [127.0.0.1:14600]
airframe:
  servos:
    swash1: {channel: 1}
    swash2: {channel: 2}
    swash3: {channel: 3}
    tail: {channel: 3}
    throttle: {channel: 8}
throttle: {flight: 1800}
rule_bases:
  roll_pitch: ../../../configs/fuzzy/maxi-joker.yaml
  collective: ../../../configs/fuzzy/maxi-joker.yaml
  yaw: ../../../configs/fuzzy/maxi-joker.yaml
flight_plan: {takeoff_altitude_m: 5}
formation: {file: ../valid/formation.yaml}
