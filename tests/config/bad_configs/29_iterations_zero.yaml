# expect: sim.iterations
sim: {iterations: 0}
