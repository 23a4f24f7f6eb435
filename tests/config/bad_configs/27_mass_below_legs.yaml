# expect: is not more than the leg parts
robot: {mass: 0.01}
