# Pitch (issue 16; paper §VII: "the pitch motion of the robot is unstable"): the torso free in
# heave and pitch about its own COM (roll, yaw and surge held), from rest and level at 60 mm.
# A run pitches over when |pitch| passes 45 deg.  A passive tail, 150 mm behind the torso with
# 5 g at its tip 70 mm below the COM, with and without a 30 mm drag plate there.
# 4 COM positions x 6 frequencies x 2 front-rear phases x 2 tails = 96 runs of at most 3 s
# (pace and trot are the same motion in the sagittal plane: a 180-deg rear shift only swaps the
# rear legs left-right, so 90 deg is the other phase).  The Table I robot without a tail is the
# report's pitch study and python -m wr_jax pitch-model's.
name: pitch
experiment: pitch
run:
  height: 0.06
robot:
  tail: {length: 0.15, mass: 0.005, drop: 0.07}
pitch:
  max_time: 3.0
  transient: 1.0
  trajectories:                       # pitch vs time: the Table I robot, and the tail with its plate
    - {frequency: 9, robot.tail.length: 0.0}
    - {frequency: 9, robot.tail.plate_radius: 0.03}
sweep:
  frequency: [7, 8, 9, 10, 11, 12]          # Hz
  com: [0.09, 0.129, 0.17, 0.21]            # m, COM ahead of the rear crank axis (Table I: 0.129)
  gait.front_rear_phase: [0, 90]            # deg
  robot.tail.plate_radius: [0.0, 0.03]      # m (0: the tail's mass alone)
