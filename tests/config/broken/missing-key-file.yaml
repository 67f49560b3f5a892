# The fleet key file does not exist.
kind: ugv
role: beta
vehicle: {sysid: 26, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14726
  bus:
    send_to: [127.0.0.1:14600]
    signing:
      key_file: no-such-fleet.key
      link_id: 26
leader: {sysid: 1}
formation: {file: ../valid/formation.yaml}
