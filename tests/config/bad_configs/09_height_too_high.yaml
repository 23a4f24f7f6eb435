# expect: run.height
run: {height: 2.0}
