# gamma is given twice.
kind: formation
r_star: 7
gamma: 0.5
kappa: 1.0
dr_in: 3
dr_out: 4
dr_avoid: 5
eps: 1.0e-4
gamma: 0.6
