# The convoy-protection swarm's UAV beta (paper section 4): a notional position-controlled UAV
# (configs/vehicles/notional-uav.yaml) whose own autopilot flies it in GUIDED; this companion turns
# the formation field around the convoy lead's enclosing ellipse into velocity setpoints
# (companion.nodes.uav_guided). The scenario's `swarms:` entry copies it for each of the forty UAVs
# and replaces the system id, the name and the signing link id.
kind: uav
role: beta
control: guided

vehicle:
  sysid: 200          # the template's own id; each swarm member gets first_sysid + k
  name: uav-beta

field:
  origin: {lat: 47.397742, lon: 8.545594, alt: 488.0}

links:
  vehicle:
    connection: udpout:127.0.0.1:14780
    timeout_s: 1.0
  bus:
    bind: 127.0.0.1:14880
    send_to: [127.0.0.1:14600]
    # 43 vehicles share the radio: every UAV decodes every other's broadcast (N^2). Positions at
    # 3 Hz are extrapolated by velocity x age (~0.5 m at the 3-4 m/s closing speeds seen at the
    # ring's tips, against a 3 m avoidance distance); 126 positions/s on the channel (~6.7 kB/s
    # signed) fit a WiFi mesh, not a 57.6 kbit/s SiK radio. Heartbeats only announce liveness
    # and the airframe type.
    position_rate_hz: 3
    heartbeat_rate_hz: 0.2
    signing:
      passphrase: hybrid-swarm-sitl      # simulation only; in the field use key_file (mode 600)
      link_id: 200

loop_rate_hz: 5

leader:
  sysid: 101          # the convoy lead: it broadcasts the ellipse enclosing the convoy
  timeout_s: 2.0      # ten missed 5 Hz broadcasts (an interference burst); the centre is
                      # extrapolated by its velocity meanwhile. Then: hover in place.

failsafe:
  peer_timeout_s: 2.5   # a peer is avoided (extrapolated) through four missed broadcasts

guided:
  max_speed_mps: 6.0
  gain: 2.5             # m/s per unit of field (about 1 at the band's edge)
  feed_forward: true    # plus the ellipse centre's velocity
  shape_feed_forward: true   # plus the ring's own motion as the ellipse turns and stretches
  lookahead_s: 0.5      # avoidance between where this UAV and each peer will be in 0.5 s: damps
                        # it against the autopilot's ~0.5 s velocity lag (0: the paper's)
  closing_decel_mps2: 1.5   # no peer closed on faster than the pair brakes from before dR_avoid
  altitude_gain: 0.5
  max_climb_mps: 1.5
  position_rate_hz: 5   # GLOBAL_POSITION_INT from the autopilot, at the loop rate

flight_plan:
  takeoff_altitude_m: 15.0

formation:
  file: ../formation/convoy.yaml
