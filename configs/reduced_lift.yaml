# The lift map of configs/lift.yaml from the reduced-order model (closed-form legs at ideal
# crank speed, the same water wrench): an independent cross-check, in about a second.
name: reduced_lift
experiment: fixed
model: reduced
sweep:
  frequency: {start: 5, stop: 13, num: 9}
  height: {start: 0.02, stop: 0.09, num: 15}
  footpad: [rigid, compliant]
