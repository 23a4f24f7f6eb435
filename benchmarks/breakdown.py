"""Where a step's time goes: the suite's batch program with one part replaced by a stand-in.

    python -m benchmarks.breakdown [--batch N] [--steps N] [--out FILE]

Each part of the exact engine's step is in turn replaced by a stand-in that returns arrays of the
same shapes from a few cheap operations on its inputs (so XLA can neither drop the part's inputs
nor fold the stand-in into a constant), and the suite's workload (``benchmarks.roofline``: 10 Hz
fixed base, both pads, 16 strips) is run in a fresh process for each, one after the other:

- ``water``: the pads' wrench (``water.foot_wrench`` as ``signals`` calls it);
- ``dynamics``: the equations of motion and the pads' kinematics (``exact.dynamics``);
- ``signals``: everything ``signals.signals`` does (the water, the cavities, the controller, the
  step's signals);
- ``dynamics+signals``: both, leaving the loop, the statistics, the solve and the integration.

A part's share is 1 - (the whole step's rate / the rate without it): the time it takes, as a
fraction of the step.  A stand-in changes the numbers the run produces, so this is a measurement
of time only.  (The step runs the same number of steps either way: the workload has no early
stop.)
"""

from __future__ import annotations

import argparse
from pathlib import Path

from .files import child_json, write_result

ROOT = Path(__file__).resolve().parents[1]
PARTS = ("none", "water", "dynamics", "signals", "dynamics+signals")
CHILD = """
import json, sys
import jax, jax.numpy as jnp
from wr_jax.backends import exact
from wr_jax.physics import signals as S
from benchmarks import roofline
part = {part!r}

def stand_in(shapes, *inputs):
    s = sum(jnp.sum(jnp.asarray(x, jnp.float32)) for x in inputs) * 1e-6
    return jax.tree.map(lambda sd: jnp.full(sd.shape, 0.01, sd.dtype) + s.astype(sd.dtype), shapes)

if part == "water":
    real_water = S.foot_wrench
    def water(p, r, v, w, **kw):
        return stand_in(jax.eval_shape(lambda: real_water(p, r, v, w, **kw)), p, r, v, w)
    S.foot_wrench = water
if "dynamics" in part:
    real_dyn = exact.dynamics
    def dynamics(m, state, layout, links):
        shapes = jax.eval_shape(lambda: real_dyn(m, state, layout, links))
        out = stand_in(shapes, state.qpos, state.qvel)
        return out._replace(mass=out.mass + jnp.eye(out.mass.shape[-1], dtype=out.mass.dtype))
    exact.dynamics = dynamics
if "signals" in part:
    real_sig = exact.signals
    def signals(kin, mass, bias, basis, t, params, static, cavity=None):
        shapes = jax.eval_shape(lambda: real_sig(kin, mass, bias, basis, t, params, static, cavity))
        return stand_in(shapes, kin.pad_pos, kin.pad_jacp, mass, bias)
    exact.signals = signals
r = roofline.measure({batch}, {steps}, log=lambda m: None)
print(json.dumps({{"part": part, "env_steps_per_s": r["env_steps_per_s"]}}))
"""


def measure(part: str, batch: int, steps: int) -> float:
    return child_json(CHILD.format(part=part, batch=batch, steps=steps), ROOT)["env_steps_per_s"]


def run(batch: int, steps: int, log=print) -> dict:
    rates = {part: measure(part, batch, steps) for part in PARTS}
    whole = rates["none"]
    rows = [
        {"part": p, "env_steps_per_s": r, "share": 1.0 - whole / r if p != "none" else 1.0}
        for p, r in rates.items()
    ]
    log(f"| part replaced (batch {batch}) | env-steps/s | the part's share of a step |")
    log("|---|---|---|")
    for row in rows:
        share = "–" if row["part"] == "none" else f"{row['share']:.0%}"
        log(f"| {row['part']} | {row['env_steps_per_s']:,.0f} | {share} |")
    return {"batch": batch, "steps": steps, "rows": rows}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="benchmarks.breakdown", description=__doc__)
    ap.add_argument("--batch", type=int, default=256)
    ap.add_argument("--steps", type=int, default=400)
    ap.add_argument("--out", type=Path)
    args = ap.parse_args(argv)
    write_result(run(args.batch, args.steps), args.out, "breakdown")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
