# How uncertain is the lift map? The quantities the paper only estimates, drawn together:
# every point of the map below runs the same Saltelli sample of them (64 base samples, 7 runs
# each for 5 parameters: 448 runs a point, 5,388 in all, one engine call); the study writes
# each point's Sobol indices and the 90% band of lift (docs/design.md, "Uncertainty").
# wr-jax uncertainty configs/uncertainty.yaml   (~4 min on the 2-core CPU)
name: uncertainty
experiment: fixed
sweep:
  frequency: [7, 8, 9, 10, 11, 12]   # Hz, the paper's running range
  height: [0.05]                     # m, the separation the paper calls optimal (50-60 mm)
  footpad: [rigid, compliant]
uncertainty:
  samples: 64
  seed: 0
  statistic: lift
  band: 0.9
  parameters:
    # C_D* = 0.703 is a disc's coefficient from the literature [17]: +-20%.
    water.drag_coefficient: {start: 0.56, stop: 0.84}
    # The folded pad's radius ratio r_R / r = 1/4 (paper §IV-A): 0.15-0.35.
    water.footpads.compliant: {start: 0.15, stop: 0.35}
    # Fresh water at 5-35 degC (the paper gives no temperature): 994-1000 kg/m^3.
    water.density: {start: 994.0, stop: 1000.0}
    # The two readings of the paper that docs/model.md chose between, each equally likely.
    water.hydrostatic: [always, stroke]
    water.compliant_shape: [disc, band]
