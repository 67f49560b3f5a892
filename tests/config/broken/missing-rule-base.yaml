# The yaw rule base does not exist.
kind: uav
role: alpha
vehicle: {sysid: 27, name: heli}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14727
  bus:
    send_to: [127.0.0.1:14600]
throttle: {flight: 1800}
rule_bases:
  roll_pitch: ../../../configs/fuzzy/maxi-joker.yaml
  collective: ../../../configs/fuzzy/maxi-joker.yaml
  yaw: ../fuzzy/no-such-rules.yaml
flight_plan: {takeoff_altitude_m: 5}
formation: {file: ../valid/formation.yaml}
