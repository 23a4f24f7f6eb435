# Gradient-based design (issue 15, wr-jax optimize): the lowest running frequency at which the
# rigid-pad robot carries its weight.  Frequency and COM height are design variables too: at the
# optimum the mean lift equals the weight at the height where it peaks.  The pad radius, the crank
# l2 and the coupler extension l5 may move +-10% from Table I (at +-30% the optimum runs to the
# frequency's lower bound, where the paper's cavity model no longer holds: docs/design.md).
name: design_frequency
experiment: fixed
run: {frequency: 9.0, height: 0.05, footpad: rigid}
optimize:
  objective: frequency
  goal: minimize
  bounds:
    frequency: [3.0, 12.0]        # Hz
    height: [0.03, 0.08]          # m, COM above the water
    radius: [0.018, 0.022]        # m, Table I 0.020
    l2: [0.01962, 0.02398]        # m, Table I 0.0218
    l5: [0.05616, 0.06864]        # m, Table I 0.0624
  min_lift: weight
  starts: 3
  max_iterations: 30
sweep:
  frequency: {start: 3, stop: 12, num: 10}
