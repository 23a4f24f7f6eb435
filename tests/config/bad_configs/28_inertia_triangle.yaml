# expect: triangle inequality
robot: {inertia: {roll: 2.0e-3, roll_ballast: false}}
