# eps must be smaller than kappa.
kind: formation
r_star: 7
gamma: 0.5
kappa: 0.01
dr_in: 3
dr_out: 4
dr_avoid: 5
eps: 0.02
