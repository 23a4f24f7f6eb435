# expect: sim.average_cycles: is not a number
sim: {average_cycles: .nan}
