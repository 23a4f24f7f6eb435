# expect: run.footpad
run: {footpad: spiky}
