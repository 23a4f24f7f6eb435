# expect: not valid YAML
sweep: {frequency: [7, 8}
