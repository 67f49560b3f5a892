# drive.max_sped_mps is misspelt.
kind: ugv
role: beta
vehicle: {sysid: 22, name: ugv}
field:
  origin: {lat: 47.4, lon: 8.5}
links:
  vehicle:
    connection: udpout:127.0.0.1:14722
  bus:
    send_to: [127.0.0.1:14600]
leader: {sysid: 1}
formation: {file: ../valid/formation.yaml}
drive:
  max_sped_mps: 2.0
