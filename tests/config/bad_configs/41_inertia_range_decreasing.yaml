# expect: inertia_range
roll: {inertia_range: [1.0e-2, 1.0e-5]}
