# expect: neither a list of values
sweep: {frequency: 7}
