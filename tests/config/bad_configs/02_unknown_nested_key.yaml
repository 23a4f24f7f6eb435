# expect: did you mean 'robot.mass'
robot: {mas: 0.1}
