# expect: sweep.sampling.seed: no such setting 'sampling.seed'
sweep: {sampling.seed: [1, 2]}
