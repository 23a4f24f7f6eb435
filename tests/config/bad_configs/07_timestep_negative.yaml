# expect: sim.timestep
sim: {timestep: -0.001}
