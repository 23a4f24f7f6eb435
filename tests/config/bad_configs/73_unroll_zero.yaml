# expect: sim.unroll: Input should be greater than or equal to 1
sim: {unroll: 0}
