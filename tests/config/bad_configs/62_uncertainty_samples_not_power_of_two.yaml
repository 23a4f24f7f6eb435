# expect: uncertainty.samples: samples = 48: Saltelli's Sobol points are balanced only in powers of two
uncertainty:
  samples: 48
  parameters: {water.drag_coefficient: {start: 0.56, stop: 0.84}}
