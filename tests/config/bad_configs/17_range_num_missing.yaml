# expect: sweep.height.num: Field required
sweep: {height: {start: 0.02, stop: 0.09}}
