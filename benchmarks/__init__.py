"""wr_jax benchmark suite: ``python -m benchmarks [--quick] [--gpu] [--out FILE]``."""
