# Valid on its own; checked together with the other file, system id 2 is taken twice.
kind: ugv
role: beta
vehicle: {sysid: 2, name: ugv-b}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14742
  bus:
    send_to: [127.0.0.1:14600]
leader: {sysid: 1}
formation: {file: ../../valid/formation.yaml}
