"""A point's numbers do not depend on its chunk (issue 44): the same grid on chunk sizes 7, 64 and
256, over 2, 3 or 4 CPU devices and at another place in its call, bit for bit on every variable.

Each run is a child process (the device count is fixed when JAX starts); the session's compile
cache is shared with them (conftest).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

CODE = """
import json, sys
import jax, numpy as np
from wr_jax import config
from wr_jax.config import grid
from wr_jax.engine import programs, runner
sim, sweep, out = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
cfg = config.from_dict({"sim": {"warmup_cycles": 0.5, "average_cycles": 1, **sim},
                        "sweep": sweep})
f, info = runner.run(cfg, grid.axes(cfg), quiet=True)
np.savez(out, **f)
(program,) = programs.table().values()
print("RESULT" + json.dumps({"devices": jax.local_device_count(), "chunks": info.chunks,
                             "all_reduces": program.as_text().count(" all-reduce(")}))
"""

FREQUENCIES = [6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0]
# frequency and height are traced per point: a sub-grid of them runs the same program, its points
# at other places in their call.
SWEEP = {"frequency": FREQUENCIES, "height": [0.04, 0.05, 0.06], "footpad": ["rigid", "compliant"]}


def _run(tmp_path, devices: int, sweep=SWEEP, **sim) -> tuple[dict, dict]:
    out = tmp_path / f"d{devices}-{len(os.listdir(tmp_path))}.npz"
    env = dict(os.environ, WR_JAX_CPU_DEVICES=str(devices))
    env.pop("XLA_FLAGS", None)
    proc = subprocess.run(
        [sys.executable, "-c", CODE, json.dumps(sim), json.dumps(sweep), str(out)],
        capture_output=True,
        text=True,
        env=env,
        timeout=600,
    )
    assert proc.returncode == 0, proc.stderr
    info = json.loads(
        next(line[6:] for line in proc.stdout.splitlines() if line.startswith("RESULT"))
    )
    assert info["devices"] == devices
    with np.load(out) as z:
        return {k: z[k] for k in z.files}, info


def _differing(a: dict, b: dict) -> list[str]:
    assert set(a) == set(b)
    return [k for k in a if not np.array_equal(a[k], b[k], equal_nan=True)]


@pytest.fixture(scope="module")
def reference(tmp_path_factory):
    return _run(tmp_path_factory.mktemp("invariance"), 2, chunk_size=64)


@pytest.mark.parametrize(("devices", "chunk"), [(2, 7), (2, 256), (3, 64), (4, 7)])
def test_a_point_is_bit_identical_on_any_chunk_and_device_count(
    reference, tmp_path, devices, chunk
):
    ref, _ = reference
    got, info = _run(tmp_path, devices, chunk_size=chunk)
    assert _differing(got, ref) == [], f"{devices} devices, chunk {chunk}"
    # Each device runs its own loop (batch._per_device): the devices exchange one number a
    # segment, the count of points still going, and nothing inside the loop.
    assert info["all_reduces"] == 1


def test_a_point_is_bit_identical_at_another_place_in_its_call(reference, tmp_path):
    ref, _ = reference
    sub = {"frequency": FREQUENCIES[4:], "height": [0.06], "footpad": SWEEP["footpad"]}
    got, _ = _run(tmp_path, 2, sweep=sub, chunk_size=64)
    # The reference's points of the sub-grid: the design is frequency-major (f, h, pad).
    i = [(f * 3 + 2) * 2 + p for f in range(4, 7) for p in range(2)]
    assert _differing(got, {k: v[i] for k, v in ref.items()}) == []


def test_the_call_width_is_what_fixes_the_numbers(reference, tmp_path):
    """The check above can fail: a program of another width rounds otherwise.  A call of one
    simulation here: XLA compiles it without a loop over the batch.  (Before issue 46, 128 a device
    also differed from 64. With the small products fused rather than library dots, widths of 16,
    64, 128 and 256 a device were seen to give the same bits. XLA's code changes with the width in
    steps, not at every width.)"""
    ref, _ = reference
    got, _ = _run(tmp_path, 2, chunk_size=256, block=1)
    assert _differing(got, ref) != []
    for k in ("lift", "lift_max", "thrust"):  # ... at float32 rounding
        np.testing.assert_allclose(got[k], ref[k], rtol=2e-5, atol=1e-6, err_msg=k)


def test_one_device_runs_the_unpartitioned_program_equal_to_rounding(reference, tmp_path):
    ref, _ = reference
    got, info = _run(tmp_path, 1, chunk_size=64)
    assert info["all_reduces"] == 0
    for k in ("lift", "lift_max", "thrust"):
        np.testing.assert_allclose(got[k], ref[k], rtol=2e-5, atol=1e-6, err_msg=k)
