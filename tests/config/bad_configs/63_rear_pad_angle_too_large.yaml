# expect: robot.rear.pad_angle
robot: {rear: {pad_angle: 60}}
