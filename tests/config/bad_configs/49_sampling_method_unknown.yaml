# expect: sampling.method: Input should be 'grid', 'random', 'sobol' or 'lhs'
sampling: {method: halton, samples: 64}
sweep: {frequency: {start: 5, stop: 13}}
