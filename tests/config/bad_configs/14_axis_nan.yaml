# expect: sweep.frequency[1]
sweep: {frequency: [7, .nan]}
