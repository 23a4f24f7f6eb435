# Sensitivity map (issue 15): the rigid-pad lift map with its derivatives with respect to the
# design, by forward-mode AD through the rollout (wr_jax.sensitivity).  Each point adds
# d_<statistic>_d_<parameter> for lift, thrust, motor power and lift per watt; the figure
# sensitivity_map.png draws the lift's elasticities (theta / lift) d lift / d theta.
# 6 frequencies x 5 heights = 30 runs, 7 parameters: a few minutes on a 2-core CPU.
name: sensitivity
experiment: fixed
run: {footpad: rigid}
sweep:
  frequency: {start: 7, stop: 12, num: 6}     # Hz
  height: {start: 0.03, stop: 0.07, num: 5}   # m, COM above the undisturbed surface
derivatives: [radius, l2, l5, h_com, front_rear_phase, drag_coefficient, pullout_ratio]
