# expect: derivatives: run.frequency of the vertical experiment
experiment: vertical
derivatives: [frequency, radius]
