# Convergence of the lift map in the strip count of the water wrench.
name: convergence_strips
sweep:
  water.n_strips: [4, 8, 16, 32, 64, 128]
  frequency: [7, 12]
  height: [0.03, 0.05, 0.07]
  footpad: [rigid, compliant]
