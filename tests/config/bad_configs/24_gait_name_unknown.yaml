# expect: unknown gait 'gallop'
gait: {front_rear_phase: gallop}
