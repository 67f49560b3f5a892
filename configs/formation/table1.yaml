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
# What a follower adds to the paper's field (docs/equations.md, "Beyond the paper"); the values
# are the defaults. `beyond_paper: paper` flies eqs 1-16 alone (a leader broadcasts the seven
# parameters above only).
beyond_paper:
  centering_gain: 1.0        # spring off the band's edges (0: the paper's flat band)
  accuracy_sigmas: 2.0       # dR_avoid widened by 2 sigma of each pair's GPS difference (0: off)
  accuracy_correlation: 0.95 # of two receivers' errors in one field (most of it is shared)
  heading_rate_deg_s: 10.0   # a stale FORMATION's heading held, then turned at most this fast
  heading_hold_s: 10.0       #   (null rate: the leader's track or yaw at once)
  approach_gain_per_m: 0.25  # beyond the band, the field x (1 + 0.25 per m further out) (0: off)
  turn_feed_forward: false   # feed-forward of the own place on the turning ring: helps 8 trucks
                             # and R* 15 m, hurts a round ring and 90-degree corners (true: on)
  tangential_yield: 1.0      # the rear drift scaled by 1 - 1.0 x the push of the neighbours
                             #   ahead against it: a queue does not press into itself (0: off)
