"""JAX's persistent compilation cache: where it lives, and that a cached program changes nothing."""

from __future__ import annotations

from pathlib import Path

import jax
import numpy as np
from conftest import fast_config

from wr_jax.config import grid
from wr_jax.engine import batch, compile_cache, programs, runner


def test_where_the_cache_lives(monkeypatch, tmp_path):
    monkeypatch.delenv(compile_cache.ENV, raising=False)
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert compile_cache.cache_dir("auto") == tmp_path / "xdg" / "wr_jax" / "jax"
    monkeypatch.delenv("XDG_CACHE_HOME")
    assert compile_cache.cache_dir("auto") == Path.home() / ".cache" / "wr_jax" / "jax"
    monkeypatch.setenv(compile_cache.ENV, str(tmp_path / "env"))
    assert compile_cache.cache_dir("auto") == tmp_path / "env"
    monkeypatch.setenv(compile_cache.ENV, "off")
    assert compile_cache.cache_dir("auto") is None
    # The config's own setting wins over the environment.
    assert compile_cache.cache_dir(str(tmp_path / "cfg")) == tmp_path / "cfg"
    assert compile_cache.cache_dir("off") is None


def test_off_as_yaml_reads_it(tmp_path):
    # A bare `off` is YAML's false: in a file and on the command line it still switches the cache
    # off.
    from wr_jax import config

    assert config.set_values(["sim.compile_cache=off"]) == {"sim.compile_cache": False}
    assert (
        config.with_overrides(config.from_dict({}), {"sim.compile_cache": False}).sim.compile_cache
        == "off"
    )
    path = tmp_path / "c.yaml"
    path.write_text("sim: {compile_cache: off}\n")
    assert config.load(path).sim.compile_cache == "off"


def _must_not_trace(*args):
    raise AssertionError("the batch program was traced although its exported file was there")


def test_a_cached_program_gives_bit_identical_results(tmp_path, monkeypatch):
    where = tmp_path / "cache"
    base = {"sweep": {"frequency": [9.0], "height": [0.05]}}
    off = fast_config(sim={"compile_cache": "off"}, **base)
    on = fast_config(sim={"compile_cache": str(where)}, **base)
    try:
        programs.clear()
        plain, _ = runner.run(off, grid.axes(off), quiet=True)
        programs.clear()
        cold, _ = runner.run(on, grid.axes(on), quiet=True)
        entries = list(where.glob("*-cache"))
        assert entries, "the compiled batch program was not written to the cache"
        exported = list((where / "programs").glob("*.jaxexport"))
        assert len(exported) == 1, "the exported batch program was not written"
        programs.clear()  # a new process in all but name: the program comes from the files
        with (
            monkeypatch.context() as mp
        ):  # read back, not traced: tracing starts with the start program
            mp.setattr(batch, "_start", _must_not_trace)
            warm, _ = runner.run(on, grid.axes(on), quiet=True)
        assert sorted(where.glob("*-cache")) == sorted(entries)  # read back, nothing compiled anew
        assert list((where / "programs").glob("*.jaxexport")) == exported
        for k in plain:
            np.testing.assert_array_equal(cold[k], plain[k], err_msg=k)
            np.testing.assert_array_equal(warm[k], plain[k], err_msg=k)
    finally:
        compile_cache.configure("auto")  # back to the session's cache (conftest)


def test_an_unreadable_program_file_is_traced_anew(tmp_path, capfd):
    where = tmp_path / "cache"
    cfg = fast_config(
        sim={"compile_cache": str(where)}, sweep={"frequency": [9.0], "height": [0.05]}
    )
    try:
        programs.clear()
        first, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
        (program,) = (where / "programs").glob("*.jaxexport")
        program.write_bytes(program.read_bytes()[:1000])  # a truncated file (a full disk, a kill)
        programs.clear()
        again, _ = runner.run(cfg, grid.axes(cfg), quiet=True)
        assert "ignoring unreadable cached program" in capfd.readouterr().err
        np.testing.assert_array_equal(again["lift"], first["lift"])
        assert program.stat().st_size > 1000  # written anew
    finally:
        compile_cache.configure("auto")


def test_program_names_are_the_same_in_every_process_and_change_with_the_code(monkeypatch):
    """The file name of a program is a digest of what shapes it; MJX's static arrays sit in
    wrappers whose repr is an address, so the name must be built from their contents."""
    from wr_jax.backends._mjx import put_model
    from wr_jax.physics.model import compile_model

    cfg = fast_config()
    trees = [jax.tree_util.tree_structure(put_model(compile_model(cfg)[0])) for _ in range(2)]
    text = compile_cache._canonical(trees[0])
    assert " at 0x" not in text and text == compile_cache._canonical(trees[1])
    assert " at 0x" in repr(trees[0])  # what a plain repr would have put in the name
    name = compile_cache.program_key(trees[0], (3, 4))
    assert (
        name
        == compile_cache.program_key(trees[1], (3, 4))
        != compile_cache.program_key(trees[0], (3, 5))
    )
    monkeypatch.setattr(compile_cache, "code_hash", lambda: "another version of the package")
    assert compile_cache.program_key(trees[0], (3, 4)) != name
    assert compile_cache.program_key(object()) is None  # known only by its address: never cached


def test_a_trajectory_program_is_exported_and_read_back(tmp_path, monkeypatch):
    # traces.record's program goes through the cache's programs/ as the batch program does: a
    # process that finds the file does not trace it, and the frames are bit-identical.
    from wr_jax.engine import traces

    where = tmp_path / "cache"
    cfg = fast_config(sim={"compile_cache": str(where)})
    try:
        compile_cache.configure(cfg.sim.compile_cache)
        programs.clear()
        cold = traces.record(cfg, 40)
        assert len(list((where / "programs").glob("*.jaxexport"))) == 1
        programs.clear()  # a new process in all but name
        monkeypatch.setattr(traces, "track", lambda *a: _must_not_trace())
        warm = traces.record(cfg, 40)
        np.testing.assert_array_equal(warm.qpos, cold.qpos)
        np.testing.assert_array_equal(warm.out.pad_force, cold.out.pad_force)
        assert np.isfinite(cold.qpos).all() and cold.qpos.shape == (40, cold.model.nq)
    finally:
        compile_cache.configure("auto")


def test_a_warm_derivative_run_neither_traces_nor_compiles(tmp_path, monkeypatch):
    # The derivatives' programs go through the program layer as the sweep's do: exported to the
    # cache's programs/, so a process that finds them reads them back (no trace of the rollout)
    # and XLA's compile is a read of JAX's cache (no new entry); the values are bit-identical.
    from wr_jax.studies import sensitivity

    where = tmp_path / "cache"
    cfg = fast_config(
        sim={"compile_cache": str(where)}, sweep={"frequency": [9.0, 11.0], "height": [0.05]}
    )
    design = grid.design(cfg)
    try:
        compile_cache.configure(cfg.sim.compile_cache)
        programs.clear()
        cold = sensitivity.derivatives(cfg, design, ["frequency"])
        exported = sorted((where / "programs").glob("*.jaxexport"))
        entries = sorted(where.glob("*-cache"))
        assert len(exported) == 1 and entries
        programs.clear()  # a new process in all but name
        monkeypatch.setattr(sensitivity, "simulate", _must_not_trace)
        warm = sensitivity.derivatives(cfg, design, ["frequency"])
        assert sorted((where / "programs").glob("*.jaxexport")) == exported
        assert sorted(where.glob("*-cache")) == entries  # nothing compiled anew
        assert not any(p.traced for p in programs.table().values())
        for c, w in zip(cold, warm, strict=True):
            for k in c:
                assert np.isfinite(c[k]).all(), k
                np.testing.assert_array_equal(w[k], c[k], err_msg=k)
    finally:
        compile_cache.configure("auto")
