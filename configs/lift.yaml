# Lift map (paper Fig. 4, boundary condition I): torso fixed at a height, cranks driven at the
# swept frequency; mean lift over 3 whole crank cycles after a 1-cycle warm-up.
# 9 frequencies x 15 heights x 2 footpads = 270 runs; a few minutes on a 2-core CPU.
name: lift
experiment: fixed
sweep:
  frequency: {start: 5, stop: 13, num: 9}     # Hz
  height: {start: 0.02, stop: 0.09, num: 15}  # m, COM above the undisturbed surface
  footpad: [rigid, compliant]
