# expect: sweep.water.n_strips: water.n_strips takes whole numbers; sample it from a list of values
sampling: {method: random, samples: 16}
sweep: {water.n_strips: {start: 8, stop: 32}}
