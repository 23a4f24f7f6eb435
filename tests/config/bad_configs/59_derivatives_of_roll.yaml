# expect: derivatives need experiment fixed or vertical, model full
experiment: roll
derivatives: [radius]
