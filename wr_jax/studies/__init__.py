"""Studies built on the engine: the grid search (the API), design derivatives, the optimiser,
uncertainty, the roll boundary and convergence checks."""
