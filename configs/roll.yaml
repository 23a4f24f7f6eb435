# Roll stability (paper §VI): the eq. 14-15 pendulum boundary (Fig. 9) and the 3-D roll
# simulation (torso free to heave and roll) over roll inertia x running frequency, pace and trot.
# 7 inertias x 6 frequencies x 2 gaits = 84 runs of 3 s, plus the fixed-base f_max runs.
name: roll
experiment: roll
run:
  height: 0.06          # initial COM height (m); the body settles by itself
  roll: 2.0             # initial roll (deg): a small disturbance
roll:
  max_time: 3.0
  transient: 1.0
  trajectories:         # Fig. 10: 7 Hz with the paper's 1.2e-3 kg m^2, and the prototype
    - {frequency: 7, inertia: 1.2e-3, gait: pace}
    - {frequency: 7, inertia: 3.99e-5, gait: pace}
    - {frequency: 7, inertia: 3.99e-5, gait: trot}
sweep:
  inertia: [3.99e-5, 8.0e-5, 1.6e-4, 3.2e-4, 6.4e-4, 1.2e-3, 2.4e-3]   # kg m^2 (robot.inertia.roll)
  frequency: [7, 8, 9, 10, 11, 12]                                     # Hz
  gait: [pace, trot]
