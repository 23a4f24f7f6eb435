# expect: sim.integrator
sim: {integrator: verlet}
