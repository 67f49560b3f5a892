# r_star is not a number.
kind: formation
r_star: abc
gamma: 0.5
kappa: 1.0
dr_in: 3
dr_out: 4
dr_avoid: 5
eps: 1.0e-4
