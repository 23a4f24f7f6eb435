# expect: sweep.robot.mass[1]
sweep: {robot.mass: [0.06, -1]}
