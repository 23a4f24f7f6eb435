# expect: sampling.samples: Input should be greater than or equal to 1
sampling: {method: random, samples: 0}
sweep: {frequency: {start: 5, stop: 13}}
