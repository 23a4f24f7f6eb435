"""The validation report end to end (quick), and the reduced-order model against MJX."""

from __future__ import annotations

import numpy as np

from wr_jax import reduced, report


def test_reduced_matches_mjx_on_a_small_grid(tiny_sweep):
    # Target 5% of the largest lift (issue 7); measured ~1% on configs/lift.yaml.
    cfg, ax, flat, _ = tiny_sweep
    f, h, pad = (np.asarray(a.values, dtype=object)[grid_idx] for a, grid_idx in
                 zip(ax, np.stack(np.unravel_index(np.arange(8), (2, 2, 2))), strict=True))
    red = reduced.fixed_base(cfg, f.astype(float), h.astype(float), pad.astype(str))
    scale = np.abs(flat["lift"]).max()
    assert np.abs(red["lift"] - flat["lift"]).max() < 0.05 * scale
    assert np.abs(red["lift_max"] - flat["lift_max"]).max() < 0.05 * np.abs(flat["lift_max"]).max()


def test_quick_report_is_complete(tmp_path):
    res = report.build(tmp_path, quick=True, log=lambda m: None)
    rows = res["claims"]
    assert len(rows) == 12
    for r in rows:
        assert r["claim"] and r["paper"] and r["ours"] and isinstance(r["agree"], bool)
        assert r["agree"] or r["cause"], f"a difference needs its cause: {r['claim']}"
    text = (tmp_path / "report.md").read_text()
    assert text.count("| agree |") - 1 + text.count("| differ |") == 12  # minus the header row
    for fig in ("fig3_foot_path.png", "lift/lift_map.png", "height/steady_height.png", "roll/pendulum.png",
                "roll/roll_vs_time.png", "convergence.png"):
        assert (tmp_path / fig).stat().st_size > 1000, fig
    # Converged: the finest two levels differ by < 1% in both time step and strip count.
    for axis, study in res["convergence"].items():
        assert study[-1]["change_from_previous"] < 0.01, axis
    assert res["reduced"]["max_error"] < 0.05
    assert res["reduced"]["vertical_max_mm"] < 2.0
