# expect: samples is required for method 'sobol'
sampling: {method: sobol}
sweep: {frequency: {start: 5, stop: 13}}
