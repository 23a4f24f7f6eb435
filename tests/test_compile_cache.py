"""JAX's persistent compilation cache: where it lives, and that a cached program changes nothing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from conftest import fast_config

from wr_jax import batch, compile_cache, engine, grid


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


def test_a_cached_program_gives_bit_identical_results(tmp_path):
    where = tmp_path / "cache"
    base = {"sweep": {"frequency": [9.0], "height": [0.05]}}
    off = fast_config(sim={"compile_cache": "off"}, **base)
    on = fast_config(sim={"compile_cache": str(where)}, **base)
    try:
        batch.clear_cache()
        plain, _ = engine.run(off, grid.axes(off), quiet=True)
        batch.clear_cache()
        cold, _ = engine.run(on, grid.axes(on), quiet=True)
        entries = list(where.glob("*-cache"))
        assert entries, "the compiled batch program was not written to the cache"
        batch.clear_cache()  # a new process in all but name: the program comes from the files
        warm, _ = engine.run(on, grid.axes(on), quiet=True)
        assert sorted(where.glob("*-cache")) == sorted(entries)  # read back, nothing compiled anew
        for k in plain:
            np.testing.assert_array_equal(cold[k], plain[k], err_msg=k)
            np.testing.assert_array_equal(warm[k], plain[k], err_msg=k)
    finally:
        compile_cache.configure("auto")  # back to the session's cache (conftest)
