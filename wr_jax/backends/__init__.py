"""One simulation step and loop on each engine: the exact engine (the joint tree in the closed-form
loops' coordinates, the default), the soft-loop MJX and MuJoCo Warp engines, C MuJoCo, and the
reduced model."""
