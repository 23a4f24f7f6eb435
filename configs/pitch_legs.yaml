# What the legs themselves can do for the pitch (issue 16): the Table I robot without a tail, the
# rear pair's pads turned on their couplers (robot.rear.pad_angle) and its crank axis set higher or
# lower (robot.rear.h_com; the front pair keeps the paper's 11 mm and 0 deg).  The torso is free in
# heave and pitch about its COM, from rest and level at 60 mm, like configs/pitch.yaml.
# 6 frequencies x 5 rear pad angles x 3 rear crank heights = 90 runs (15 models, one program).
name: pitch_legs
experiment: pitch
run:
  height: 0.06
pitch:
  max_time: 3.0
  transient: 1.0
  trajectories:                       # pitch vs time at 7 Hz: the paper's pads, the rear pads at -40 deg
    - {frequency: 7, robot.rear.pad_angle: 0}
    - {frequency: 7, robot.rear.pad_angle: -40}
sweep:
  frequency: [7, 8, 9, 10, 11, 12]              # Hz
  robot.rear.pad_angle: [-40, -30, -20, 0, 20]  # deg (front: 0)
  robot.rear.h_com: [0.0, 0.011, 0.02]          # m below the COM (front: 0.011)
