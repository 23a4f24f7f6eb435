# expect: limits.max_loop_gap
limits: {max_loop_gap: -1}
