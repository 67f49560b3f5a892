# eps must be in (0, 0.5).
kind: formation
r_star: 7
gamma: 0.5
kappa: 1.0
dr_in: 3
dr_out: 4
dr_avoid: 5
eps: 0.7
