# expect: sweep.height.stop = 1.5
sampling: {method: lhs, samples: 10}
sweep: {height: {start: 0.02, stop: 1.5}}
