# The lift map as a scrambled Sobol sample instead of a grid: 1024 points over the same
# frequency and height ranges as configs/lift.yaml, both footpads; a dataset indexed by
# 'sample' and a scatter figure (lift_samples.png).  ~1 min on a 2-core CPU.
name: sobol_lift
experiment: fixed
sampling: {method: sobol, samples: 1024, seed: 0}
sweep:
  frequency: {start: 5, stop: 13}      # Hz, drawn uniformly
  height: {start: 0.02, stop: 0.09}    # m
  footpad: [rigid, compliant]          # half the samples each
