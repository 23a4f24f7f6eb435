# Steady-state heights (paper Fig. 7, boundary condition II): the torso slides on a vertical
# prismatic joint; each run goes until its cycle-mean height settles, it sinks, or 4 s pass.
# 12 frequencies x 9 initial heights x 2 initial velocities x 2 footpads = 432 runs (~2 min).
name: height
experiment: vertical
vertical:
  max_time: 4.0
  trajectories:
    - {frequency: 7, height: 0.07, footpad: rigid}
    - {frequency: 7, height: 0.07, footpad: compliant}
    - {frequency: 12, height: 0.07, footpad: rigid}
    - {frequency: 3, height: 0.02, velocity: -1.0, footpad: rigid}
sweep:
  frequency: {start: 3, stop: 14, num: 12}    # Hz
  height: {start: 0.01, stop: 0.09, num: 9}   # initial COM height, m
  velocity: [0.0, -1.0]                       # initial vertical velocity, m/s
  footpad: [rigid, compliant]
