"""One simulation step and loop on each engine: the exact engine (MJX's tree on the closed-form
loops, the default), the soft-loop MJX and MuJoCo Warp engines, C MuJoCo, and the reduced model."""
