# expect: sweep.frequency.start
sweep: {frequency: {start: .inf, stop: 9, num: 3}}
