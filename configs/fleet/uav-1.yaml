# UAV 1: the alpha (formation centre), a Maxi Joker class RC helicopter, in the simulator.
# On the vehicle, replace the connection strings with the serial port of the servo interface
# (e.g. /dev/ttyAMA0,921600) and the bus addresses with the field LAN's broadcast address.
kind: uav
role: alpha

vehicle:
  sysid: 1
  name: uav-1

field:
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

links:
  vehicle:
    connection: udpout:127.0.0.1:14551   # the simulated autopilot of vehicle 1
  bus:
    bind: 127.0.0.1:14601                # this vehicle's port on the simulated radio
    send_to: [127.0.0.1:14600]           # the simulated radio
    # The rate plan of the field radio (one 57.6 kbit/s radio, half of it spare; docs/
    # performance.md "Field bus"). FORMATION carries the ellipse the trucks steer by: at 5 Hz,
    # extrapolated by its velocity over its age. The trucks read this position only when no
    # FORMATION came for leader.timeout_s (their fallback) and to keep the leader's h_acc:
    # 1 Hz. Heartbeats only announce the airframe (to UAV peers and bus tools), GPS_RAW_INT
    # the h_acc that changes over seconds: 0.2 Hz each.
    position_rate_hz: 1
    heartbeat_rate_hz: 0.2
    formation_rate_hz: 5
    accuracy_rate_hz: 0.2
    signing:
      passphrase: hybrid-swarm-sitl      # simulation only; in the field use key_file (mode 600)
      link_id: 1

loop_rate_hz: 50

airframe:
  servos:
    swash1:   {channel: 1, min: 1000, neutral: 1533, max: 2000}   # hover trim: 5 deg collective
    swash2:   {channel: 2, min: 1000, neutral: 1533, max: 2000}
    swash3:   {channel: 3, min: 1000, neutral: 1533, max: 2000}
    tail:     {channel: 4, min: 1000, neutral: 1500, max: 2000}
    throttle: {channel: 8, min: 1000, neutral: 1500, max: 2000}

swash:
  azimuths_deg: [0, 120, 240]

throttle:
  flight: 1900      # full governed head speed (1350 rpm; the ESC's full-speed point)
  idle: 1000
  ramp_up_s: 10.0
  ramp_down_s: 5.0

rule_bases:
  roll_pitch: ../fuzzy/maxi-joker.yaml
  collective: ../fuzzy/maxi-joker.yaml
  yaw: ../fuzzy/maxi-joker.yaml

# The hover collective the controller finds for itself, on top of the servos' neutral (beyond
# the paper: docs/equations.md; rate_per_s: 0 is the paper's table alone).
collective_trim: {rate_per_s: 0.025, zone_m: 1.0, limit: 0.4, still_mps: 0.2, sink_rate_per_s: 0.05}

flight_plan:                 # a 30 m square at 10 m, back over the pad, land
  takeoff_altitude_m: 10.0
  waypoints:
    - [30.0, 0.0, 10.0]
    - [30.0, 30.0, 10.0]
    - [0.0, 30.0, 10.0]
    - [0.0, 0.0, 10.0]
  acceptance_radius_m: 1.0
  hold_s: 5.0
  takeoff_timeout_s: 60.0    # short of take-off altitude this long after the climb: land
  land_timeout_s: 30.0       # not down this long after the descent's bottom: sink at
  land_fallback_sink_mps: 0.3   # this rate until touchdown (null timeouts: none)
  land: true

formation:
  file: ../formation/table1.yaml

failsafe:
  gps_max_jump_m: 5.0
  peer_timeout_s: 1.0

logging:
  level: INFO
