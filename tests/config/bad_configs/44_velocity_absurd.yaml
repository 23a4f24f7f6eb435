# expect: run.velocity
run: {velocity: 100}
