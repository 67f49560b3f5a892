# Table 1 of the paper: the formation field parameters of the field experiment (metres).
# The ring r = R* is an ellipse 7 m along the direction of travel and 14 m across it.
kind: formation
r_star: 7.0      # R*: semi-axis along the heading
gamma: 0.5       # a/b: semi-axis ratio (b = R*/gamma = 14 m)
kappa: 1.0       # avoidance gain
dr_in: 3.0       # band width inside R*
dr_out: 4.0      # band width outside R*
dr_avoid: 5.0    # minimum distance between robots
eps: 1.0e-4      # tolerance of the limiting functions
tangential: rear # gather at the rear of the ring (the paper's SGN)
