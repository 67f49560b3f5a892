# A convoy lead with inline formation values and waypoints in both forms.
kind: ugv
role: convoy
vehicle: {sysid: 13, name: convoy-lead}
field:
  origin: {lat: -33.9, lon: 151.2, alt: 20}
links:
  vehicle:
    connection: udpout:127.0.0.1:14613
    gcs_sysid: 250
  bus:
    bind: 127.0.0.1:14613
    send_to: [127.0.0.1:14600]
    signing: {passphrase: correct horse battery, link_id: 13}
formation:
  r_star: 7
  gamma: 0.5
  kappa: 1
  dr_in: 3
  dr_out: 4
  dr_avoid: 5
  eps: 1.0e-4
drive:
  output: guided
  max_speed_mps: 2.5
convoy:
  waypoints:
    - [0, 0]
    - [50.5, 0]
    - {lat: -33.8995, lon: 151.2005}
  speed_mps: 1.5
  lead: true
  members: [14, 15]
  clearance_m: 2.5
