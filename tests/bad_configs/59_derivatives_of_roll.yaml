# expect: derivatives need experiment fixed, model full
experiment: roll
derivatives: [radius]
