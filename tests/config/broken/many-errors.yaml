# Several problems in one file: all are reported.
kind: ugv
role: beta
vehicle: {sysid: 0, name: ugv}
field:
  origin: {lat: 91, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14730
    gcs_sysid: "255"
  bus:
    bind: 127.0.0.1:70000
    send_to: [127.0.0.1:14600]
leader: {sysid: 1, timeout_s: -1}
formation: {file: ../valid/formation.yaml}
drive:
  steering_pwm: {min: 1000, neutral: 2100, max: 2000}
  output: servo
