"""Execution: devices, compiled and cached batch programs, chunks sized to the memory, the
resumable store, and the chunk loop that runs a design (``runner``); trajectories of a few runs."""
