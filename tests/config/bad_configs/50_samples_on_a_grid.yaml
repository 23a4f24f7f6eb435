# expect: samples = 64 is only used by method random, sobol or lhs
sampling: {samples: 64}
sweep: {frequency: {start: 5, stop: 13, num: 9}}
