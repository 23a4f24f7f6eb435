# Calibration (issue 48): fit the drag coefficient C_D* and the compliant pad's pull-out ratio to
# a table of fixed-base lift, the test a prototype on a force sensor above a tank gives.
# The shipped table, fit_lift.csv, is SYNTHETIC (its header says the truth and the command that
# made it): the model at C_D* = 0.85, ratio 0.35, plus 2% noise, over the sweep below.
#   wr-jax fit configs/fit_lift.yaml          (~1 min on the 2-core CPU; docs/fit.md)
# Bring real data as a CSV of the same columns: a column per swept setting, lift in N, lift_sd.
name: fit_lift
experiment: fixed
sweep:                                # where the synthetic table was "measured"
  frequency: [7, 8, 9, 10, 11, 12]    # Hz
  height: [0.04, 0.05, 0.06]          # m, COM above the undisturbed surface
  footpad: [rigid, compliant]
fit:
  data: fit_lift.csv                  # beside this file
  parameters:
    water.drag_coefficient: [0.3, 1.5]
    water.footpads.compliant: [0.05, 0.6]
