# Free running (issue 16): the torso free in surge, heave and pitch, starting level at 60 mm at
# 0.5 m/s forward; does the robot run on water, and how fast?  6 frequencies x 2 COM positions.
name: free
experiment: free
run:
  height: 0.06
  speed: 0.5
pitch:
  max_time: 3.0
  transient: 1.0
  trajectories:
    - {frequency: 9}
sweep:
  frequency: [7, 8, 9, 10, 11, 12]   # Hz
  com: [0.129, 0.21]                 # m
