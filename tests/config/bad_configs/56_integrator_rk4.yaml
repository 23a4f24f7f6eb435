# expect: sim.integrator: Input should be 'euler' or 'implicitfast'
sim: {integrator: rk4}
