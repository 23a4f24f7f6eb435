# expect: backend warp computes in float32
backend: warp
sim: {precision: float64}
