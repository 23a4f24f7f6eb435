# expect: sweep.footpad[1]
sweep: {footpad: [rigid, spiky]}
