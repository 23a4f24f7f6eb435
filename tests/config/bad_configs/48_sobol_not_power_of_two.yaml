# expect: Sobol points are balanced only in powers of two (e.g. 1024)
sampling: {method: sobol, samples: 1000}
sweep: {frequency: {start: 5, stop: 13}}
