# The vehicle link has no port; the bus address no host.
kind: ugv
role: beta
vehicle: {sysid: 23, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udp:127.0.0.1
  bus:
    send_to:
      - 127.0.0.1:14600
      - :14600
leader: {sysid: 1}
formation: {file: ../valid/formation.yaml}
