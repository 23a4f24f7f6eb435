# Convergence of the lift map in the time step (each value compiles separately).
# Solver settings are the defaults; solref's timeconst (2 ms) stays >= 2 dt for every value.
name: convergence_dt
sweep:
  sim.timestep: [1.0e-3, 5.0e-4, 2.5e-4, 1.25e-4]
  frequency: [7, 12]
  height: [0.03, 0.05, 0.07]
  footpad: [rigid, compliant]
