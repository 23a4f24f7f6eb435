# expect: sweep.sampling.seed: the sampling settings choose the points; they cannot be swept
sweep: {sampling.seed: [1, 2]}
