# expect: sweep.height.num
sweep: {height: {start: 0.02, stop: 0.09, num: 0}}
