# expect: sweep.water.density[0]
sweep: {water.density: [0]}
