# A minimal beta UGV: everything not given takes its safe default.
kind: ugv
role: beta
vehicle: {sysid: 12, name: beta-truck}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: /dev/ttyAMA0,921600
  bus:
    send_to: [192.168.10.255:14600]
leader: {sysid: 11}
formation: {file: formation.yaml}
