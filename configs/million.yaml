# Scale demonstration (issue 6): a 1 000 000-point lift map of a cheap configuration.
# Short horizon: no warm-up, one averaged crank cycle (77-100 ms at 10-13 Hz) at a 2 ms step and
# 8 strips, ~45 steps a run; the physics is the default model's, but the coarse step and the
# missing warm-up make these lifts a few per cent rougher than configs/lift.yaml's.
# Needs --yes (more than 100 000 points); its time and peak memory are in benchmarks/README.md.
name: million
experiment: fixed
sim: {timestep: 0.002, warmup_cycles: 0, average_cycles: 1}
water: {n_strips: 8}
sweep:
  frequency: {start: 10, stop: 13, num: 500}     # Hz
  height: {start: 0.03, stop: 0.08, num: 1000}   # m
  footpad: [rigid, compliant]
