# expect: sweep.frequency[0]
sweep: {frequency: [fast]}
