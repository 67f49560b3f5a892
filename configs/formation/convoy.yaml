# The band and spacing of the UAV swarm around a convoy (paper section 4). R* and gamma are
# replaced at run time by the convoy lead's enclosing ellipse (configs/fleet/convoy-101.yaml:
# 11 m around every truck, semi-axes >= 22 m); these give the band widths, the spacing of forty
# UAVs on the ring, and the ring used around the lead's position until the first broadcast
# (a = 40 m along the road, b = 22 m across: the strung-out convoy).
kind: formation
r_star: 40.0
gamma: 1.82
kappa: 1.0
dr_in: 3.0
dr_out: 4.0
# 40 UAVs need a ring of at least 40 x 1.1 x dr_avoid = 132 m: the 22 m minimum semi-axis gives
# 138 m when the convoy is bunched (near circular) and ~200 m when it is strung out.
dr_avoid: 3.0
eps: 0.0001
# No tangential flow: with forty UAVs the paper's "rear" mode (both halves of the ring pulled to
# the rear) piles them up there; spacing along the ring comes from the avoidance field alone.
tangential: none
