# Gradient-based design (issue 15, wr-jax optimize): the lowest running frequency at which the
# rigid-pad robot carries its weight.  Frequency and COM height are design variables too: at the
# optimum the mean lift equals the weight at the height where it peaks — the height the free body
# settles at there (the fold of the steady heights, docs/vertical.md).  The pad radius, the crank
# l2 and the coupler extension l5 may move +-30% from Table I.  Run the same file with only
# frequency and height in the bounds (--set) for the Table I robot's own minimum (docs/design.md).
name: design_frequency
experiment: fixed
run: {frequency: 9.0, height: 0.05, footpad: rigid}
optimize:
  objective: frequency
  goal: minimize
  bounds:
    frequency: [3.0, 12.0]   # Hz
    height: [0.03, 0.08]     # m, COM above the water
    radius: [0.014, 0.026]   # m, Table I 0.020
    l2: [0.01526, 0.02834]   # m, Table I 0.0218
    l5: [0.04368, 0.08112]   # m, Table I 0.0624
  min_lift: weight
  starts: 3
  max_iterations: 30
sweep:
  frequency: {start: 3, stop: 12, num: 10}
