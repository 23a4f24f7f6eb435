"""The batched engine: vmapped equals looped, stacked models equal separate ones, statistics."""

from __future__ import annotations

import functools

import jax
import numpy as np
import pytest
from conftest import fast_config
from mujoco import mjx

from wr_jax import config
from wr_jax.backends import rollout
from wr_jax.backends.rollout import simulate
from wr_jax.config import grid
from wr_jax.engine import batch, precision, programs, runner
from wr_jax.physics.model import compile_model
from wr_jax.physics.params import run_params, static_of

# One run alone vs the same run in a batch: same float32 operations, but XLA may fuse and
# vectorise a batch differently, so agreement is to rounding, not bit for bit.
BATCH_RTOL = 2e-4


def test_vmapped_equals_looped(tiny_sweep):
    cfg, ax, flat, _ = tiny_sweep
    mj, lay = compile_model(cfg)
    m = mjx.put_model(mj)
    static = static_of(cfg, lay)
    one = jax.jit(lambda p: simulate(m, p, static))
    idx = grid.index_grid(ax)
    for i in (0, 3, 6):
        f, h, pad = (a.values[j] for a, j in zip(ax, idx[i], strict=True))
        cols = {"run.frequency": [f], "run.height": [h], "run.footpad": [pad]}
        p = jax.tree.map(lambda x: np.float32(x[0]), run_params(cfg, cols))
        alone = one(p)
        assert (
            int(alone["steps"]) == flat["steps"][i]
        )  # a point that is done stops in the batch too
        for k in ("lift", "thrust", "lift_max", "lift_min", "loop_gap_max"):
            np.testing.assert_allclose(
                float(alone[k]), flat[k][i], rtol=BATCH_RTOL, atol=1e-6, err_msg=k
            )


@pytest.mark.parametrize(
    "backend, stage, traces", [("exact", "kinematics", 0), ("mjx-soft", "fwd_position", 1)]
)
def test_programs_over_one_model_structure_trace_mjx_once(monkeypatch, backend, stage, traces):
    # The soft engine's MJX stages are jitted at module level (rollout._kinematics): a second
    # program over the same model (here with another strip count, so another program) takes
    # their trace from JAX's cache.  The exact engine runs no MJX stage (its own forward
    # kinematics, backends.bodies; MJX's tree is only its tests' reference, issue 46).
    jax.clear_caches()
    traced = []
    original = getattr(mjx, stage)
    monkeypatch.setattr(mjx, stage, lambda m, d: traced.append(1) or original(m, d))
    for strips in (8, 12):
        cfg = fast_config(backend=backend, water={"n_strips": strips})
        mj, lay = compile_model(cfg)
        p = jax.tree.map(lambda x: np.float32(x[0]), run_params(cfg, {"run.frequency": [9.0]}))
        jax.eval_shape(
            functools.partial(simulate, static=static_of(cfg, lay)), mjx.put_model(mj), p
        )
    assert len(traced) == traces


def test_loop_anchors_of_a_host_model_inside_a_trace():
    # batch.cast leaves a host model's arrays numpy; the step indexes them inside a trace.
    mj, lay = compile_model(fast_config())
    m = batch.cast(mjx.put_model(mj), np.float32)
    got = jax.jit(lambda: rollout.loop_anchors(m.eq_data, lay))()
    np.testing.assert_array_equal(got, np.asarray(m.eq_data)[lay.loop_eq, :6].reshape(-1, 2, 3))


def test_tiny_sweep_statistics(tiny_sweep):
    cfg, ax, flat, info = tiny_sweep
    assert flat["valid"].all()
    assert info.n_points == 8 and info.env_steps > 0 and info.compile_s > 0
    # Mean lift lies between the cycle extrema; per-leg means add up to the total.
    assert np.all(flat["lift_min"] <= flat["lift"]) and np.all(flat["lift"] <= flat["lift_max"])
    np.testing.assert_allclose(flat["leg_lift"].sum(axis=1), flat["lift"], rtol=1e-4)
    # Higher frequency, more lift (same height and pad): index order is (f, h, pad), pad fastest.
    lift = flat["lift"].reshape(2, 2, 2)
    assert np.all(lift[1] > lift[0])
    # The compliant pad loses less when pulling out: more lift than rigid everywhere here.
    assert np.all(lift[..., 1] > lift[..., 0])
    assert np.all(flat["tracking_error_rms"] < 0.05)


def test_stacked_models_equal_separate_compiles():
    # Roll inertia is a model field: points with different inertia share one batch.
    base = {"sweep": {"frequency": [9.0], "height": [0.05]}}
    cfg = fast_config(**{**base, "sweep": {**base["sweep"], "robot.inertia.roll": [4e-5, 1e-3]}})
    stacked, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
    cfg_b = fast_config(robot={"inertia": {"roll": 1e-3}}, **base)
    alone, _ = runner.run(cfg_b, grid.axes(cfg_b), quiet=True)
    np.testing.assert_allclose(stacked["lift"][1], alone["lift"][0], rtol=BATCH_RTOL)


def test_stack_models_marks_only_differing_leaves():
    a = mjx.put_model(compile_model(fast_config())[0])
    b = mjx.put_model(compile_model(fast_config(robot={"inertia": {"roll": 1e-3}}))[0])
    stacked, varying = batch.stack_models([a, b])
    leaves = jax.tree_util.tree_leaves(stacked)
    assert 0 < sum(varying) < len(leaves)
    picked = batch.select_model(stacked, varying, 1)
    np.testing.assert_allclose(np.asarray(picked.body_inertia), np.asarray(b.body_inertia))


def test_native_backend_matches_soft_mjx(tiny_sweep):
    """C MuJoCo on all cores (mujoco.batch) against the soft-loop MJX engine: the same model, soft
    loop closures, wrench, controller, metrics.

    Tolerance 2e-3 relative: MJX runs float32 and closes loops with its own -Jdot qdot fix
    (docs/model.md: its connect rows lack the term), C MuJoCo float64 with its native rows; the
    loop gaps and solver softness differ slightly, so lift agrees to ~1e-4, not to rounding.
    """
    cfg, ax, _, _ = tiny_sweep
    soft_cfg = config.with_overrides(cfg, {"backend": "mjx-soft"})
    flat, _ = runner.run(soft_cfg, grid.axes(soft_cfg), quiet=True)
    native_cfg = config.with_overrides(cfg, {"backend": "native"})
    nat, _ = runner.run(native_cfg, grid.axes(native_cfg), quiet=True)
    assert nat["valid"].all()
    scale = np.abs(flat["lift"]).max()
    for k in ("lift", "thrust", "lift_max", "lift_min"):
        np.testing.assert_allclose(nat[k], flat[k], atol=2e-3 * scale, err_msg=k)
    assert nat["loop_gap_max"].max() < 0.5e-3


def test_float32_matrix_products_are_traced_at_full_precision():
    """sim.matmul_precision (default highest) reaches every dot of the compiled sweep program: a
    GPU's default is TF32, under which the 2 ms step of configs/million.yaml diverged
    (benchmarks/README.md)."""
    cfg = fast_config(sweep={"frequency": [9.0]})
    runner.run(cfg, grid.design(cfg), quiet=True)
    highest = [p for (k, _), p in programs.table().items() if k[-1] == "highest"]
    dots = [line for p in highest for line in p.as_text().splitlines() if " dot(" in line]
    assert highest and dots
    assert all("operand_precision={highest,highest}" in line for line in dots), dots[0]


def _one_program(cfg):
    """The compiled batch program of ``cfg``'s single group and its chunk's arguments."""
    seen = {}
    compiled = batch.compiled

    def grab(static, varying, *args, optimize="run", before_compile=None):
        seen["args"] = args
        seen["program"], fresh = compiled(static, varying, *args, optimize=optimize)
        return seen["program"], fresh

    batch.compiled, saved = grab, batch.compiled
    try:
        with precision.precision(cfg):
            runner.run(cfg, grid.axes(cfg), quiet=True)
    finally:
        batch.compiled = saved
    return seen["program"], seen["args"]


def test_a_chunk_run_in_segments_is_the_chunk_run_at_once():
    # Two frequencies: the 12 Hz run is done first and must keep its state while 7 Hz goes on.
    cfg = fast_config(sweep={"frequency": [7.0, 12.0], "height": [0.05]})
    program, args = _one_program(cfg)
    whole = program(*args, segment_steps=10**6)
    seen = []
    parts = program(
        *args, segment_steps=37, on_segment=lambda steps, going: seen.append((steps, going))
    )
    for k in whole:
        np.testing.assert_array_equal(parts[k], whole[k], err_msg=k)
    steps, going = zip(*seen, strict=True)
    assert steps == tuple(37 * (i + 1) for i in range(len(seen))) and going[-1] == 0
    # All running (the call's padding copies the 12 Hz point), then only the slower one.
    assert going[0] == len(args[2]) and 1 in going
    assert steps[-2] < int(whole["steps"].max()) <= steps[-1]

    def stop(steps, going):
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):  # a stop between segments ends the chunk there
        program(*args, segment_steps=37, on_segment=stop)


def test_an_unrolled_loop_stops_each_point_at_its_own_step():
    # sim.unroll 3: the loop tests every 3 steps, but the 12 Hz point (done first) and a segment
    # end of 37 steps (not a multiple of 3) still stop each point at its own step.
    cfg = fast_config(sweep={"frequency": [7.0, 12.0], "height": [0.05]})
    program, args = _one_program(cfg)
    rolled, rolled_args = _one_program(config.with_overrides(cfg, {"sim.unroll": 3}))
    once, parts = program(*args, segment_steps=10**6), rolled(*rolled_args, segment_steps=37)
    np.testing.assert_array_equal(parts["steps"], once["steps"])
    for k in (
        "lift",
        "thrust",
        "lift_max",
        "loop_gap_max",
    ):  # XLA fuses the unrolled body its own way
        np.testing.assert_allclose(parts[k], once[k], rtol=1e-5, atol=1e-6, err_msg=k)


def test_progress_within_a_chunk_is_logged(capfd, monkeypatch):
    monkeypatch.setattr(runner._Progress, "LOG_EVERY_S", 0.0)
    monkeypatch.setattr(batch.ChunkProgram, "FIRST_SEGMENT", 50)
    monkeypatch.setattr(batch.ChunkProgram, "SEGMENT_S", 1e-9)  # the smallest segments: 8 steps
    cfg = fast_config(sweep={"frequency": [9.0], "height": [0.05]})
    flat, _ = runner.run(cfg, grid.axes(cfg), quiet=False)
    lines = [x for x in capfd.readouterr().err.splitlines() if ": step " in x]
    total = int(flat["steps"][0])
    assert lines[0].startswith(f"chunk 1/1: step 50/{total}, 1 of 1 going")
    assert lines[1].startswith(f"chunk 1/1: step 58/{total}, 1 of 1 going")
    assert len(lines) == (total - 50 + 7) // 8  # every segment but the last (nothing left going)


def test_compiled_from_two_threads_builds_each_program_once(monkeypatch):
    # Threads compile side by side (runner.compile_threads): a program one thread is building is
    # waited for by the other, not built twice; a failed build is forgotten (a retry builds).
    import threading
    import time as time_mod

    builds = []
    trace = None  # never called: _build is the stand-in

    def slow_build(key, static, trace, optimize, shardings):
        builds.append(key)
        time_mod.sleep(0.3)
        if static == "bad":
            raise RuntimeError("no")
        return object()

    monkeypatch.setattr(programs, "_build", slow_build)
    monkeypatch.setattr(programs, "_TABLE", {})
    got = []
    threads = [
        threading.Thread(target=lambda: got.append(programs.compiled("k", "s", np.zeros(3), trace)))
        for _ in range(2)
    ]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert len(builds) == 1
    assert got[0][0] is got[1][0] and sorted(fresh for _, fresh in got) == [False, True]
    for _ in range(2):
        with pytest.raises(RuntimeError):
            programs.compiled("k", "bad", np.zeros(3), trace)
    assert len(builds) == 3


def test_programs_compiled_ahead_are_the_ones_the_run_uses():
    # Two strip counts: two programs, compiled side by side by runner.compile_programs; the run
    # then compiles nothing and its results are bit-identical to a run that compiled its own.
    cfg = fast_config(sweep={"frequency": [10.0], "height": [0.05], "water.n_strips": [8, 12]})
    design = grid.design(cfg)
    programs.clear()
    assert runner.compile_programs(cfg, design) == 2
    ahead, info = runner.run(cfg, design, quiet=True)
    assert info.compiles == 0
    programs.clear()
    own, info = runner.run(cfg, design, quiet=True)
    assert info.compiles == 2
    for k in ("lift", "thrust", "lift_max", "steps"):
        np.testing.assert_array_equal(ahead[k], own[k], err_msg=k)
