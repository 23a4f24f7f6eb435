# expect: did you mean 'robot'
robto: {mass: 0.1}
