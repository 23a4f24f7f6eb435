# Derivatives of the free body's steady height (issue 15): the torso on its vertical slide, rigid
# pads, from 74 mm at rest; each run goes on to vertical.max_time (no stop when settled: the stop
# is a jump in time that a derivative cannot follow) and the steady height is its mean over the
# last sim.average_cycles crank cycles (end_height).  d_steady_height_d_<parameter> per frequency,
# by forward-mode AD through the rollout (wr_jax.sensitivity); the frequency itself is not offered
# (docs/design.md).  python -m wr_jax sensitivity configs/height_derivatives.yaml compares AD with
# central differences at the run point (9.7 Hz).
name: height_derivatives
experiment: vertical
sim: {precision: float64}
run: {frequency: 9.7, height: 0.074, footpad: rigid}
vertical: {max_time: 1.5}
sweep:
  frequency: [8.3, 9.7, 11.3]   # Hz, off the round values (docs/design.md: window edges on a step)
derivatives: [h_com, height, radius, l2, l5, mass]
