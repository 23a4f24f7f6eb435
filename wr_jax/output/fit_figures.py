"""The figures of ``wr-jax fit``: the residuals, and measured against fitted over each axis."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from wr_jax.output.plots import _save, plt


def _axes_of(data) -> list[int]:
    """The data's numeric row columns with more than one value (the figure's x axes)."""
    out = []
    for j, a in enumerate(data.design.axes):
        numeric = all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in a.values)
        if numeric and len(a.values) > 1:
            out.append(j)
    return out


def _groups(data) -> tuple[list[str], np.ndarray]:
    """A label per row from its non-numeric columns (the footpad), for the figures' colours."""
    cols = [j for j, a in enumerate(data.design.axes) if j not in _axes_of(data)]
    cols = [j for j in cols if len(data.design.axes[j].values) > 1]
    if not cols:
        return [""], np.zeros(data.n_rows, int)
    labels = [
        ", ".join(str(data.design.axes[j].values[data.design.index[r, j]]) for j in cols)
        for r in range(data.n_rows)
    ]
    names = list(dict.fromkeys(labels))
    return names, np.array([names.index(x) for x in labels])


def residuals(res, path: Path | None = None):
    """Each row's residual, (fitted - measured) / sd (or / s, the estimated scale)."""
    data = res.data
    fig, ax = plt.subplots(figsize=(6.5, 3.6))
    r = res.residuals
    names, group = _groups(data)
    for i, stat in enumerate(data.stats):
        for g, name in enumerate(names):
            rows = np.nonzero(group == g)[0]
            ax.plot(
                rows + 1,
                r[rows, i],
                "o^sD"[i % 4],
                color=f"C{g}",
                ms=4,
                label=" ".join(x for x in (stat, name) if x),
            )
    for y in (-2, 2):
        ax.axhline(y, color="0.6", lw=0.8, ls="--")
    ax.axhline(0, color="0.3", lw=0.8)
    scale = "s (estimated)" if res.scale_estimated else "sd"
    ax.set_xlabel("row of the data")
    ax.set_ylabel(f"(fitted - measured) / {scale}")
    ax.set_title(f"{res.cfg.name}: chi^2 {res.chi2:.3g}, {res.dof} dof", fontsize=9)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    return _save(fig, path)


def fitted(res, path: Path | None = None):
    """Measured (with its sd) against the fitted model (with its band from the parameters'
    covariance) over each swept axis: a panel per statistic and axis."""
    data = res.data
    xs: list[int | None] = list(_axes_of(data)) or [None]
    names, group = _groups(data)
    fig, axes = plt.subplots(
        len(data.stats),
        len(xs),
        figsize=(4.6 * len(xs), 3.6 * len(data.stats)),
        squeeze=False,
    )
    lvl = f"{res.cfg.fit.level:.0%}"
    for i, stat in enumerate(data.stats):
        for k, j in enumerate(xs):
            ax = axes[i, k]
            x = (
                np.arange(data.n_rows) + 1.0
                if j is None
                else np.asarray(data.design.arrays[j], float)[data.design.index[:, j]]
            )
            width = 0.012 * (np.ptp(x) or 1.0)
            for g, name in enumerate(names):
                rows = np.nonzero(group == g)[0]
                sd = None if data.sd is None else data.sd[rows, i]
                ax.errorbar(
                    x[rows] - width,
                    data.y[rows, i],
                    yerr=sd,
                    fmt="o",
                    ms=4,
                    color=f"C{g}",
                    label=f"measured {name}".strip(),
                )
                ax.errorbar(
                    x[rows] + width,
                    res.model[rows, i],
                    yerr=res.band[rows, i],
                    fmt="_",
                    ms=9,
                    color=f"C{g}",
                    alpha=0.6,
                    label=f"fitted, {lvl} band {name}".strip(),
                )
            ax.set_xlabel("row" if j is None else data.columns[j])
            ax.set_ylabel(stat)
            ax.grid(alpha=0.3)
            if i == 0 and k == 0:
                ax.legend(fontsize=7)
    fig.suptitle(
        f"{res.cfg.name}: "
        + ", ".join(
            f"{p.name} {res.theta[j]:.4g}" + (f" +- {res.se[j]:.2g}" if res.identified[j] else "?")
            for j, p in enumerate(res.params)
        ),
        fontsize=9,
    )
    fig.tight_layout()
    return _save(fig, path)
