# A flow mapping that is never closed.
kind: formation
r_star: 7
gamma: {0.5
kappa: 1.0
