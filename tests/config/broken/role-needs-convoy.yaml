# Role convoy without the convoy section.
kind: ugv
role: convoy
vehicle: {sysid: 28, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14728
  bus:
    send_to: [127.0.0.1:14600]
