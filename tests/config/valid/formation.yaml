# A valid formation (not Table 1): the tests check every value arrives typed.
kind: formation
r_star: 10
gamma: 0.8
kappa: 2.0
dr_in: 2.5
dr_out: 3.5
dr_avoid: 4
eps: 1e-3
tangential: ccw
