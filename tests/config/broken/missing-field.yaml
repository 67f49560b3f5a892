# links.vehicle has no connection string.
kind: ugv
role: beta
vehicle: {sysid: 21, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    timeout_s: 1.0
  bus:
    send_to: [127.0.0.1:14600]
leader: {sysid: 1}
formation: {file: ../valid/formation.yaml}
