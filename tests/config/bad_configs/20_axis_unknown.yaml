# expect: did you mean 'frequency'
sweep: {frequncy: [7]}
