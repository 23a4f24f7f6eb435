# expect: the list of values is empty
sweep: {frequency: []}
