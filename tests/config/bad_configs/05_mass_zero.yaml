# expect: robot.mass
robot: {mass: 0}
