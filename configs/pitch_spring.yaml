# A spring-loaded tail (issue 16): the pitch config's tail (150 mm, 5 g at its tip 70 mm below
# the COM, a 30 mm drag plate) on a hinge at its root with a torsion spring, against the rigid
# tail.  The spring is preloaded to hold the rigid pose in still air; damping 1e-4 N m s/rad.
# Table I COM, front-rear phase 0.  6 frequencies x 4 tails = 24 runs of at most 3 s (~2 min on the 2-core CPU).
name: pitch_spring
experiment: pitch
run:
  height: 0.06
robot:
  tail: {length: 0.15, mass: 0.005, drop: 0.07, plate_radius: 0.03, damping: 0.0001}
pitch:
  max_time: 3.0
  transient: 1.0
  trajectories:
    - {frequency: 9, robot.tail.stiffness: null}
    - {frequency: 9, robot.tail.stiffness: 0.02}
sweep:
  frequency: [7, 8, 9, 10, 11, 12]                 # Hz
  robot.tail.stiffness: [null, 0.2, 0.05, 0.02]    # N m/rad (null: rigid)
