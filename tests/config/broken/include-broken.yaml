# The referenced formation file has a negative width.
kind: ugv
role: beta
vehicle: {sysid: 29, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14729
  bus:
    send_to: [127.0.0.1:14600]
leader: {sysid: 1}
formation:
  file: negative-width.yaml
