# expect: run.height
run: {height: -0.01}
