# No kind at all.
r_star: 7
