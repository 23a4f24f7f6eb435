# expect: repeat
sweep: {frequency: [7, 7]}
