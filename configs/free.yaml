# Free running (issue 16): the torso free in surge, heave and pitch, starting level at 60 mm at
# 0.5 m/s forward: does the robot run on water, and how fast?  The pitch config's tail (150 mm,
# 5 g at its tip 70 mm below the COM) with and without its 30 mm drag plate: 6 x 2 = 12 runs.
# The Table I robot without a tail: --set robot.tail.length=0 --sweep robot.tail.plate_radius=0.
name: free
experiment: free
run:
  height: 0.06
  speed: 0.5
robot:
  tail: {length: 0.15, mass: 0.005, drop: 0.07}
pitch:
  max_time: 3.0
  transient: 1.0
  trajectories:
    - {frequency: 9, robot.tail.plate_radius: 0.03}
sweep:
  frequency: [7, 8, 9, 10, 11, 12]      # Hz
  robot.tail.plate_radius: [0.0, 0.03]  # m (0: the tail's mass alone)
