# expect: given twice
sweep: {frequency: [7], run.frequency: [8]}
