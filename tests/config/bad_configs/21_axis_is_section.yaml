# expect: is a section
sweep: {robot: [1]}
