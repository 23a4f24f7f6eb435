# expect: solimp
sim: {solimp: [0.99, 1.5, 0.001]}
