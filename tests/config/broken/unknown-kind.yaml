# A typo in the kind.
kind: formaton
r_star: 7
