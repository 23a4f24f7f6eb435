# expect: sim.memory_budget_mb
sim: {memory_budget_mb: 0}
