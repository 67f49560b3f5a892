# Convoy truck 103 of the convoy-protection mission (paper section 4), in the simulator.
# All three trucks drive the same road; the lead (101) broadcasts the ellipse enclosing the convoy.
kind: ugv
role: convoy

vehicle:
  sysid: 103
  name: convoy-103

field:
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

links:
  vehicle:
    connection: udpout:127.0.0.1:14573
  bus:
    bind: 127.0.0.1:14673
    send_to: [127.0.0.1:14600]
    position_rate_hz: 10
    formation_rate_hz: 5
    signing:
      passphrase: hybrid-swarm-sitl      # simulation only; in the field use key_file (mode 600)
      link_id: 103

loop_rate_hz: 20

formation:
  file: ../formation/convoy.yaml

drive:
  max_speed_mps: 3.0

convoy:
  # A road east for 200 m, a sharp left turn, then north for 250 m (ENU metres).
  waypoints: [[0, 0], [200, 0], [200, 250]]
  speed_mps: 2.0
  lead: false
  members: []
  clearance_m: 4.0
  min_semi_axis_m: 12.0
