# A beta UAV around a convoy, with its own servo layout.
kind: uav
role: beta
vehicle: {sysid: 16, name: beta-heli}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: tcp:localhost:5760
  bus:
    send_to: [192.168.10.255:14600]
leader: {sysid: 13, timeout_s: 2}
airframe:
  servos:
    swash1: {channel: 1, min: 1100, neutral: 1520, max: 1900, reversed: true}
    swash2: {channel: 2}
    swash3: {channel: 3}
    tail: {channel: 4}
    throttle: {channel: 5}
swash: {azimuths_deg: [180, 300, 60]}
throttle: {flight: 1800, idle: 1100, ramp_up_s: 8}
rule_bases:
  roll_pitch: ../../../configs/fuzzy/maxi-joker.yaml
  collective: ../../../configs/fuzzy/maxi-joker.yaml
  yaw: ../../../configs/fuzzy/maxi-joker.yaml
flight_plan: {takeoff_altitude_m: 8, land: false}
formation: {file: formation.yaml}
