# expect: gait.crank_direction
gait: {crank_direction: 2}
