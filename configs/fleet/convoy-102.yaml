# Convoy truck 102 of the convoy-protection mission (paper section 4), in the simulator.
# All three trucks drive the same road; the lead (101) broadcasts the ellipse enclosing the convoy.
# Positions go out at 2 Hz: the lead extrapolates its members by velocity x age, and 43 vehicles
# share the field radio (the forty UAVs do not use the trucks' positions).
kind: ugv
role: convoy

vehicle:
  sysid: 102
  name: convoy-102

field:
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

links:
  vehicle:
    connection: udpout:127.0.0.1:14572
  bus:
    bind: 127.0.0.1:14672
    send_to: [127.0.0.1:14600]
    position_rate_hz: 2
    formation_rate_hz: 5
    signing:
      passphrase: hybrid-swarm-sitl      # simulation only; in the field use key_file (mode 600)
      link_id: 102

loop_rate_hz: 10

formation:
  file: ../formation/convoy.yaml

failsafe:
  peer_timeout_s: 1.5                    # a member is dropped from the ellipse after 3 missed fixes

drive:
  # RC overrides, open loop: the throttle pulse is speed / max_speed_mps of the ESC's range
  # beyond its deadband, so max_speed_mps is the E-Maxx's full-throttle speed. (GUIDED output is
  # not used: Rover signs a velocity + yaw target's speed by its north component, so a truck
  # heading east-south-east would reverse.)
  max_speed_mps: 10.0

convoy:
  # A road east for 280 m, a hairpin: a sharp left turn of 150 degrees on an 8 m radius, then
  # 450 m back west-north-west (ENU metres). The trucks start 30 m apart at x = 0, -30, -60.
  waypoints: [[-70.0, 0.0], [210.1, 0.0],
              [212.7, 0.4], [215.0, 1.7], [216.8, 3.6], [217.9, 5.9], [218.1, 8.5],
              [217.5, 11.1], [216.2, 13.3], [214.1, 14.9],
              [-175.6, 239.9]]
  speed_mps: 2.0
  lead: false
  members: []
  # The ring is the ellipse itself: 11 m around every truck (the scenario's 5 m no-fly clearance
  # plus the band's 3 m inner width plus 3 m), semi-axes >= 22 m (a 138 m ring: forty UAVs at
  # 1.1 x dR_avoid = 3.3 m spacing fit even when the convoy bunches in the turn).
  clearance_m: 11.0
  min_semi_axis_m: 22.0
