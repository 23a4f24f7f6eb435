"""A chunk sharded over several local devices (1-D mesh over the batch) gives one device's
results."""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np

CODE = """
import json, jax
from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import programs, runner
cfg = config.from_dict({"sim": {"warmup_cycles": 0.5, "average_cycles": 1, "chunk_size": 8},
                        "sweep": {"frequency": [7.0, 12.0], "height": [0.04, 0.06], "footpad":
                        ["rigid", "compliant"]}})
f, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
(program,) = programs.table().values()
print("RESULT" + json.dumps({"devices": jax.local_device_count(), "lift": f["lift"].tolist(),
                             "all_reduces": program.as_text().count(" all-reduce("),
                             "lift_max": f["lift_max"].tolist(), "valid": bool(f["valid"].all())}))
"""


def _run(devices: int) -> dict:
    env = dict(os.environ, XLA_FLAGS=f"--xla_force_host_platform_device_count={devices}")
    proc = subprocess.run(
        [sys.executable, "-c", CODE], capture_output=True, text=True, env=env, timeout=600
    )
    assert proc.returncode == 0, proc.stderr
    return json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )


def test_four_cpu_devices_match_one():
    one, four = _run(1), _run(4)
    assert one["devices"] == 1 and four["devices"] == 4 and one["valid"] and four["valid"]
    # Each device runs the program on a quarter of the batch, which XLA vectorises differently:
    # equal to float32 rounding (measured 2e-6), not bit for bit.
    for k in ("lift", "lift_max"):
        np.testing.assert_allclose(four[k], one[k], rtol=1e-5, atol=1e-6)
    # Each device runs its own loop (batch._per_device): the devices exchange one number a
    # segment, the count of points still going, and nothing inside the loop.
    assert one["all_reduces"] == 0 and four["all_reduces"] == 1
