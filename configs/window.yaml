# The paper's protocol for its running window (§V-B, Fig. 7; issue 34): the body on a vertical slide,
# started above and below the lift optimum, at rest and thrown down or up, at 3-16 Hz.  Each run ends
# settled (with the hull dry), sank (the hull afloat), splashed (flew, then sank), flew or unsettled.
# 14 frequencies x 8 initial heights x 5 initial velocities = 560 runs (~2 min on 2 CPU cores).
name: window
experiment: vertical
vertical:
  max_time: 4.0
sweep:
  frequency: {start: 3, stop: 16, num: 14}           # Hz
  height: [0.02, 0.03, 0.04, 0.05, 0.06, 0.07, 0.08, 0.09]  # initial COM height, m
  velocity: [-1.0, -0.5, 0.0, 0.5, 1.0]              # initial vertical velocity, m/s
