# expect: objective: frequency needs frequency in bounds
experiment: fixed
optimize: {objective: frequency, goal: minimize, bounds: {radius: [0.015, 0.025]}}
