# expect: run.frequency
run: {frequency: 0}
