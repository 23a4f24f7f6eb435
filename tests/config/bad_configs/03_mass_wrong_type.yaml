# expect: robot.mass
robot: {mass: heavy}
