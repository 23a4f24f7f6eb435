# expect: experiment
experiment: orbit
