# expect: sweep.sim.precision: sim.precision chooses how the sweep runs, not what it simulates
sweep: {sim.precision: [float32, float64]}
