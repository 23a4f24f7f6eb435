# Gradient-based design (issue 15, wr-jax optimize): the most lift per watt of motor power at
# 9 Hz with the COM 50 mm above the water, rigid pads, while the legs still carry the weight.
# The pad radius, the crank l2 and the coupler extension l5 may move +-30% from Table I; SLSQP
# gets exact gradients from one forward-mode run per evaluation (wr_jax.sensitivity).
name: design
experiment: fixed
run: {frequency: 9.0, height: 0.05, footpad: rigid}
optimize:
  objective: lift_per_watt
  goal: maximize
  bounds:
    radius: [0.014, 0.026]   # m, Table I 0.020
    l2: [0.01526, 0.02834]   # m, Table I 0.0218
    l5: [0.04368, 0.08112]   # m, Table I 0.0624
  min_lift: weight
  starts: 3
  max_iterations: 20
# After optimising, sweep the optimised design like any other: wr-jax sweep sweeps/design/optimize/design.yaml
sweep:
  frequency: {start: 6, stop: 12, num: 7}
