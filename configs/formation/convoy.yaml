# The band and spacing of the UAV swarm around a convoy (paper section 4). R* and gamma are
# replaced at run time by the convoy lead's enclosing ellipse; these give the band widths,
# the spacing of forty UAVs on the ring, and the values used until the first broadcast.
kind: formation
r_star: 20.0
gamma: 0.6
kappa: 1.0
dr_in: 3.0
dr_out: 4.0
dr_avoid: 4.0
eps: 0.0001
tangential: rear
