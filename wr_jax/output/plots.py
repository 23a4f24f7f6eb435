"""Figures from result datasets (matplotlib, no screen needed)."""

from __future__ import annotations

from pathlib import Path

import matplotlib
import matplotlib.patches

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import xarray as xr

from wr_jax.experiments import pitch as pitch_exp
from wr_jax.experiments import roll as roll_exp
from wr_jax.experiments import text
from wr_jax.experiments.text import weight_at_first
from wr_jax.experiments.vertical import OUTCOMES
from wr_jax.output.derivatives import derivative_names, elasticity


def _first_of_other_axes(da: xr.DataArray, keep: set[str]) -> tuple[xr.DataArray, str]:
    """Select the first value of every dim not in ``keep``; say which, of how many, in a note
    (the figure's title: it must not pass for the other values)."""
    sel = {d: 0 for d in da.dims if d not in keep}
    note = ", ".join(
        f"{da[d].attrs.get('key', d)} = {text.label(da[d].values[0])} (the first of "
        f"{da.sizes[d]}; results.nc holds all)"
        for d in sel
    )
    return da.isel(sel), ("at " + note if note else "")


def lift_map(ds: xr.Dataset, path: Path | None = None):
    """Paper Fig. 4: mean lift vs COM height, one curve per frequency, one panel per footpad."""
    if "height" not in ds.dims:
        raise ValueError("lift_map needs 'height' as a swept axis")
    lift, note = _first_of_other_axes(ds["lift"], {"height", "frequency", "footpad"})
    pads = list(lift["footpad"].values) if "footpad" in lift.dims else [None]
    freqs = list(lift["frequency"].values) if "frequency" in lift.dims else [None]
    if len(freqs) > MAX_CURVES:
        return _lift_as_map(ds, lift, pads, note, path)
    weight = weight_at_first(ds)  # at the first of the other axes, as the curves are
    fig, axes = plt.subplots(
        1, len(pads), figsize=(5.2 * len(pads), 4.2), sharey=True, squeeze=False
    )
    colors = plt.cm.viridis(np.linspace(0, 0.95, len(freqs)))
    h_mm = lift["height"].values * 1e3
    for ax, pad in zip(axes[0], pads, strict=True):
        panel = lift.sel(footpad=pad) if pad is not None else lift
        for color, f in zip(colors, freqs, strict=True):
            curve = panel.sel(frequency=f) if f is not None else panel
            ax.plot(
                h_mm,
                curve.values,
                "o-",
                ms=3,
                color=color,
                label=f"{f:g} Hz" if f is not None else None,
            )
        ax.axhline(weight, color="k", ls="--", lw=1, label=f"weight {weight:.3f} N")
        ax.set_xlabel("COM height above the water (mm)")
        ax.set_title(f"{pad} footpad" if pad is not None else "lift")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel("mean lift, four legs (N)")
    axes[0][-1].legend(fontsize=8, ncol=2)
    if note:
        fig.suptitle(note, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


# Past this many frequencies the lift map is drawn as a map (a legend would cover the panel).
MAX_CURVES = 10


def _lift_as_map(ds: xr.Dataset, lift: xr.DataArray, pads: list, note: str, path: Path | None):
    """A dense lift study as a map over (COM height, frequency) per footpad, with a colour bar, the
    weight's contour (dashed) and the best height at each frequency (white)."""
    fig, axes = plt.subplots(
        1, len(pads), figsize=(5.6 * len(pads), 4.4), sharey=True, squeeze=False
    )
    finite = lift.values[np.isfinite(lift.values)]
    norm = plt.Normalize(finite.min(), finite.max()) if finite.size else None
    h_mm, f = lift["height"].values * 1e3, lift["frequency"].values
    weight = weight_at_first(ds)
    for ax, pad in zip(axes[0], pads, strict=True):
        panel = (lift.sel(footpad=pad) if pad is not None else lift).transpose(
            "frequency", "height"
        )
        mesh = ax.pcolormesh(h_mm, f, panel.values, shading="nearest", cmap="viridis", norm=norm)
        v = panel.values
        if np.isfinite(v).any() and np.nanmin(v) < weight < np.nanmax(v):
            ax.contour(h_mm, f, v, levels=[weight], colors="k", linestyles="--", linewidths=1)
        ok = np.isfinite(v).any(axis=1)
        best = np.where(ok, h_mm[np.argmax(np.where(np.isfinite(v), v, -np.inf), axis=1)], np.nan)
        ax.plot(best, f, color="w", lw=1.2, label="best height")
        ax.set_xlabel("COM height above the water (mm)")
        ax.set_title(f"{pad} footpad" if pad is not None else "lift")
    axes[0][0].set_ylabel("crank frequency (Hz)")
    axes[0][-1].legend(
        fontsize=8, loc="upper right", title=f"dashed: weight {weight:.3f} N", title_fontsize=8
    )
    fig.colorbar(mesh, ax=axes[0].tolist(), label="mean lift, four legs (N)")
    if note:
        fig.suptitle(note, fontsize=9)
    return _save(fig, path)


def lift_samples(ds: xr.Dataset, path: Path | None = None):
    """A sampled lift study: each sample at its (COM height, frequency), coloured by mean lift.

    One panel per footpad when footpads were sampled; with only one of the two axes sampled,
    lift against it.  Invalid runs are drawn as grey crosses.
    """
    if "sample" not in ds.dims:
        raise ValueError("lift_samples needs a sampled dataset (a 'sample' dim)")
    pads = list(dict.fromkeys(ds["footpad"].values)) if "footpad" in ds.coords else [None]
    fig, axes = plt.subplots(
        1, len(pads), figsize=(5.2 * len(pads), 4.2), sharey=True, squeeze=False
    )
    lift = ds["lift"].values
    norm = plt.Normalize(np.nanmin(lift), np.nanmax(lift)) if np.isfinite(lift).any() else None
    for ax, pad in zip(axes[0], pads, strict=True):
        here = ds["footpad"].values == pad if pad is not None else np.ones(lift.shape, bool)
        ok = here & ds["valid"].values
        bad = here & ~ds["valid"].values
        if "height" in ds.coords and "frequency" in ds.coords:
            x, y = ds["height"].values * 1e3, ds["frequency"].values
            sc = ax.scatter(x[ok], y[ok], c=lift[ok], s=9, cmap="viridis", norm=norm)
            ax.set_ylabel("crank frequency (Hz)")
        else:
            name = "height" if "height" in ds.coords else "frequency"
            x = ds[name].values * (1e3 if name == "height" else 1.0)
            y = lift
            sc = None
            ax.scatter(x[ok], y[ok], s=9)
            ax.set_ylabel("mean lift, four legs (N)")
        ax.scatter(
            x[bad], y[bad], marker="x", color="0.6", s=12, label="invalid" if bad.any() else None
        )
        ax.set_xlabel(
            "COM height above the water (mm)" if "height" in ds.coords else "crank frequency (Hz)"
        )
        ax.set_title(
            f"{pad} footpad" if pad is not None else f"{ds.attrs.get('sampling', '')} samples"
        )
        ax.grid(alpha=0.3)
    if sc is not None:
        fig.colorbar(sc, ax=axes[0].tolist(), label="mean lift, four legs (N)")
    else:
        fig.tight_layout()
    return _save(fig, path)


def steady_height(ds: xr.Dataset, path: Path | None = None, min_initial: float = 0.06):
    """Paper Fig. 7: steady-state COM height vs frequency, per footpad.

    Runs started at or above ``min_initial`` (above the best-lift height, as in the paper) with
    zero initial velocity; the line is their mean, the band their range.
    """
    sh = ds["steady_height"]
    if "velocity" in sh.dims:
        sh = sh.sel(velocity=0.0) if 0.0 in sh["velocity"].values else sh.isel(velocity=0)
    if "height" in sh.dims:
        sh = sh.sel(height=sh["height"] >= min_initial - 1e-12)
    sh, note = _first_of_other_axes(sh, {"frequency", "footpad", "height"})
    pads = list(sh["footpad"].values) if "footpad" in sh.dims else [None]
    fig, ax = plt.subplots(figsize=(5.5, 4.2))
    for pad, marker in zip(pads, "os^v", strict=False):
        s = (sh.sel(footpad=pad) if pad is not None else sh) * 1e3
        mean = s.mean("height") if "height" in s.dims else s
        f = s["frequency"].values
        line = ax.plot(f, mean.values, marker + "-", label=f"{pad} footpad" if pad else None)
        if "height" in s.dims:
            ax.fill_between(
                f,
                s.min("height").values,
                s.max("height").values,
                alpha=0.2,
                color=line[0].get_color(),
            )
    ax.set_xlabel("running frequency (Hz)")
    ax.set_ylabel("steady-state COM height (mm)")
    ax.set_title(
        f"steady state from initial heights >= {min_initial * 1e3:.0f} mm"
        + (f"\n{note}" if note else ""),
        fontsize=9,
    )
    ax.grid(alpha=0.3)
    if ax.get_legend_handles_labels()[0]:  # one unnamed footpad: nothing to tell apart
        ax.legend()
    fig.tight_layout()
    return _save(fig, path)


def basin_map(ds: xr.Dataset, path: Path | None = None):
    """Outcome class over (initial height x frequency), a panel per footpad (and initial
    velocity)."""
    from matplotlib.colors import BoundaryNorm, ListedColormap

    out = ds["outcome"]
    out, note = _first_of_other_axes(out, {"frequency", "height", "footpad", "velocity"})
    pads = list(out["footpad"].values) if "footpad" in out.dims else [None]
    vels = list(out["velocity"].values) if "velocity" in out.dims else [None]
    colors = [
        "#2a9d8f",
        "#264653",
        "#e9c46a",
        "#e76f51",
        "#aaaaaa",
        "#8e3b46",
    ]  # OUTCOMES in code order
    cmap, norm = ListedColormap(colors), BoundaryNorm(np.arange(-0.5, len(OUTCOMES)), len(OUTCOMES))
    fig, axes = plt.subplots(
        len(vels), len(pads), figsize=(4.6 * len(pads), 3.8 * len(vels)), squeeze=False
    )
    for i, v in enumerate(vels):
        for j, pad in enumerate(pads):
            sel = {k: val for k, val in (("footpad", pad), ("velocity", v)) if val is not None}
            o = out.sel(sel).transpose("height", "frequency")
            f, h = o["frequency"].values, o["height"].values * 1e3
            ax = axes[i][j]
            ax.pcolormesh(_edges(f), _edges(h), o.values, cmap=cmap, norm=norm)
            ax.set_xlabel("running frequency (Hz)")
            ax.set_ylabel("initial COM height (mm)")
            title = f"{pad} footpad" if pad is not None else ""
            ax.set_title(
                title + (f", initial velocity {v:g} m/s" if v is not None else ""), fontsize=9
            )
    handles = [
        matplotlib.patches.Patch(color=c, label=n)
        for c, n in zip(colors, OUTCOMES.values(), strict=True)
    ]
    fig.legend(handles=handles, loc="lower center", ncol=len(OUTCOMES), fontsize=8)
    if note:
        fig.suptitle(note, fontsize=9)
    fig.tight_layout(rect=(0, 0.07, 1, 1))
    return _save(fig, path)


def height_trajectories(tr: xr.Dataset, path: Path | None = None):
    """COM height vs time of the chosen runs."""
    return _trajectories(tr, "height", 1e3, "COM height (mm)", (), path)


def _edges(x):
    x = np.asarray(x, float)
    if len(x) == 1:
        return np.array([x[0] - 0.5, x[0] + 0.5])
    mid = (x[1:] + x[:-1]) / 2
    return np.concatenate([[2 * x[0] - mid[0]], mid, [2 * x[-1] - mid[-1]]])


def _save(fig, path):
    if path is not None:
        fig.savefig(path, dpi=120)
        plt.close(fig)
    return fig


def pendulum(ds: xr.Dataset, path: Path | None = None):
    """Paper Fig. 9: pendulum roll frequency vs roll inertia, the running frequencies drawn."""
    fig, ax = plt.subplots(figsize=(6, 4.4))
    freqs = ds["f_max"]["frequency"].values
    colors = plt.cm.plasma(np.linspace(0, 0.85, len(freqs)))
    inertia = ds["pendulum_inertia"].values
    for color, f in zip(colors, freqs, strict=True):
        curve = ds["pendulum_frequency"].sel(frequency=f).values
        i_min = float(ds["min_inertia"].sel(frequency=f))
        ax.loglog(
            inertia,
            curve,
            color=color,
            label=f"{f:g} Hz: f_max {float(ds['f_max'].sel(frequency=f)):.2f} N",
        )
        ax.axhline(f, color=color, ls="--", lw=0.8)
        ax.plot([i_min], [f], "o", color=color)
    ax.axvline(3.99e-5, color="k", ls=":", lw=1)
    ax.axvline(1.2e-3, color="gray", ls=":", lw=1)
    ax.text(3.99e-5, ax.get_ylim()[0] * 1.1, " prototype", fontsize=8, rotation=90, va="bottom")
    ax.text(
        1.2e-3,
        ax.get_ylim()[0] * 1.1,
        " paper's bound",
        fontsize=8,
        rotation=90,
        va="bottom",
        color="gray",
    )
    ax.set_xlabel("roll moment of inertia (kg m$^2$)")
    ax.set_ylabel("pendulum roll frequency (Hz)")
    ax.set_title("roll stable where the curve is below its running frequency (dashed)", fontsize=9)
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def roll_map(ds: xr.Dataset, path: Path | None = None):
    """3-D roll amplitude (deg) over (roll inertia x frequency), a panel per gait; x = capsized,
    diamond = on its hull (upright to the end with the hull in the water)."""
    inertia_dim = "inertia" if "inertia" in ds["roll_amplitude"].dims else "robot.inertia.roll"
    amp, note = _first_of_other_axes(ds["roll_amplitude"], {inertia_dim, "frequency", "gait"})
    cap, _ = _first_of_other_axes(ds["capsized"], {inertia_dim, "frequency", "gait"})
    on_hull = (
        ds["outcome"] == roll_exp.ON_HULL
        if "outcome" in ds
        else xr.zeros_like(ds["capsized"], dtype=bool)  # a dataset from before the outcome
    )
    hull, _ = _first_of_other_axes(on_hull, {inertia_dim, "frequency", "gait"})
    gaits = list(amp["gait"].values) if "gait" in amp.dims else [None]
    fig, axes = plt.subplots(1, len(gaits), figsize=(5 * len(gaits), 4), squeeze=False, sharey=True)
    vmax = float(np.nanmax(np.degrees(amp.values))) if np.isfinite(amp.values).any() else 1.0
    for ax, g in zip(axes[0], gaits, strict=True):
        a = (amp.sel(gait=g) if g is not None else amp).transpose("frequency", inertia_dim)
        c = (cap.sel(gait=g) if g is not None else cap).transpose("frequency", inertia_dim)
        x, y = a[inertia_dim].values, a["frequency"].values
        mesh = ax.pcolormesh(
            _edges(np.log10(x)), _edges(y), np.degrees(a.values), cmap="magma_r", vmin=0, vmax=vmax
        )
        yy, xx = np.nonzero(c.values)
        ax.plot(np.log10(x)[xx], y[yy], "x", color="tab:blue", ms=9, mew=2, label="capsized")
        h = (hull.sel(gait=g) if g is not None else hull).transpose("frequency", inertia_dim)
        hy, hx = np.nonzero(h.values)
        if len(hy):
            ax.plot(
                np.log10(x)[hx],
                y[hy],
                "D",
                mfc="none",
                color="tab:brown",
                ms=7,
                ls="",
                label=roll_exp.OUTCOMES[roll_exp.ON_HULL],
            )
        ax.set_xlabel("log10 roll inertia (kg m$^2$)")
        ax.set_title(f"gait {g}" if g is not None else "", fontsize=9)
    axes[0][0].set_ylabel("running frequency (Hz)")
    fig.colorbar(mesh, ax=axes[0].tolist(), label="roll amplitude after transient (deg)")
    seen = {h.get_label(): h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]}
    if seen:
        axes[0][-1].legend(seen.values(), seen.keys(), fontsize=8, loc="upper right")
    if note:
        fig.suptitle(note, fontsize=9)
    return _save(fig, path)


def roll_trajectories(tr: xr.Dataset, path: Path | None = None):
    """Paper Fig. 10: roll angle vs time of the chosen runs, the paper's +-6 deg dotted."""
    return _trajectories(tr, "roll", 180 / np.pi, "roll angle (deg)", (-6, 6), path)


def _trajectories(tr: xr.Dataset, var: str, scale: float, ylabel: str, marks, path, ylim=None):
    fig, ax = plt.subplots(figsize=(6.5, 4))
    for c in range(tr.sizes["case"]):
        ax.plot(
            tr["time"].values,
            tr[var].isel(case=c).values * scale,
            lw=1,
            label=str(tr["label"].values[c]),
        )
    for m in marks:
        ax.axhline(m, color="gray", ls=":", lw=1)
    ax.set_xlabel("time (s)")
    ax.set_ylabel(ylabel)
    if ylim is not None:
        ax.set_ylim(*ylim)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def pitch_trajectories(tr: xr.Dataset, path: Path | None = None):
    """Pitch angle (nose up) vs time of the chosen runs; the +-45 deg limit dotted, the view clipped
    at +-90 deg (a run that pitched over goes on tumbling: the recording does not stop at the
    limit)."""
    return _trajectories(
        tr, "pitch", 180 / np.pi, "pitch angle, nose up (deg)", (-45, 45), path, ylim=(-90, 90)
    )


def _fmt(v) -> str:
    """An axis value for a title: numbers compact, names as they are."""
    return f"{v:g}" if isinstance(v, (int, float, np.number)) else str(v)


def pitch_x_axis(ds: xr.Dataset) -> str | None:
    """The pitch map's x axis: the COM offset where it is swept, else the first other numeric swept
    axis."""
    dims = [str(d) for d in ds["outcome"].dims if d != "frequency"] if "outcome" in ds else []
    for d in ("com", "robot.l_com", *dims):
        if d in dims and ds.sizes[d] > 1 and np.issubdtype(ds[d].dtype, np.number):
            return d
    return None


def pitch_map(ds: xr.Dataset, path: Path | None = None):
    """Outcome and time to failure over (x axis x frequency), a panel per other small setting; x is
    the COM offset where it is swept, else the first other numeric axis (a pad angle, a crank
    height)."""
    xaxis = pitch_x_axis(ds)
    if xaxis is None:
        raise ValueError("pitch_map needs a numeric swept axis besides the frequency")
    keep = {xaxis, "frequency"}
    panels = [str(d) for d in ds["outcome"].dims if d not in keep and ds.sizes[d] <= 4]
    out, note = _first_of_other_axes(ds["outcome"], keep | set(panels))
    fail = ds["failure_time"].sel(
        {d: out[d].values for d in out.dims if d in ds["failure_time"].dims}
    )
    labels = [
        dict(zip(panels, v, strict=True)) for v in np.ndindex(*[ds.sizes[d] for d in panels])
    ] or [{}]
    units = ds[xaxis].attrs.get("units", "")
    scale = 1e3 if units == "m" else 1.0  # lengths in mm
    xlabel = (
        "COM ahead of the rear crank axis"
        if xaxis in ("com", "robot.l_com")
        else xaxis.removeprefix("robot.")
    )
    xlabel += f" ({'mm' if units == 'm' else units})" if units else ""
    fig, axes = plt.subplots(
        1, len(labels), figsize=(4.6 * len(labels), 4), squeeze=False, sharey=True
    )
    t_max = float(np.nanmax(fail.values)) if np.isfinite(fail.values).any() else 1.0
    for ax, idx in zip(axes[0], labels, strict=True):
        o = out.isel(idx).transpose("frequency", xaxis)
        f = fail.isel(idx).transpose("frequency", xaxis)
        x, y = o[xaxis].values * scale, o["frequency"].values
        mesh = ax.pcolormesh(
            _edges(x),
            _edges(y),
            np.where(o.values == 0, np.nan, f.values),
            cmap="viridis",
            vmin=0,
            vmax=t_max,
        )
        for code, mark, colour in (
            (pitch_exp.STEADY, "o", "tab:green"),
            (pitch_exp.NOSE_DOWN, "v", "tab:red"),
            (pitch_exp.NOSE_UP, "^", "tab:orange"),
            (pitch_exp.SANK, "s", "tab:blue"),
            (pitch_exp.ON_HULL, "D", "tab:brown"),
        ):
            yy, xx = np.nonzero(o.values == code)
            if len(yy):
                ax.plot(
                    x[xx], y[yy], mark, color=colour, ms=7, ls="", label=pitch_exp.OUTCOMES[code]
                )
        ax.set_xlabel(xlabel)
        ax.set_title(
            ", ".join(
                f"{d.removeprefix('robot.')} {_fmt(ds[d].values[i])}" for d, i in idx.items()
            ),
            fontsize=8,
        )
    axes[0][0].set_ylabel("running frequency (Hz)")
    fig.colorbar(mesh, ax=axes[0].tolist(), label="time to failure (s)")
    seen = {h.get_label(): h for ax in axes[0] for h in ax.get_legend_handles_labels()[0]}
    axes[0][-1].legend(seen.values(), seen.keys(), fontsize=8, loc="upper right")
    if note:
        fig.suptitle(note, fontsize=9)
    return _save(fig, path)


def forward_speed(ds: xr.Dataset, path: Path | None = None):
    """Free running: the largest forward speed reached and the time to failure vs frequency, per
    other setting."""
    keep = {"frequency"}
    series = [str(d) for d in ds["forward_speed_max"].dims if d not in keep and ds.sizes[d] <= 4][
        :1
    ]
    speed, note = _first_of_other_axes(ds["forward_speed_max"], keep | set(series))
    fail, _ = _first_of_other_axes(ds["failure_time"], keep | set(series))
    fig, (a, b) = plt.subplots(1, 2, figsize=(10, 4))
    f = speed["frequency"].values
    for v in ds[series[0]].values if series else [None]:
        at = {series[0]: v} if series else {}
        label = f"{series[0].split('.')[-1]} {v:g}" if series else None
        a.plot(f, speed.sel(at).values, "o-", label=label)
        b.plot(f, fail.sel(at).values, "s-", label=label)
    a.set_ylabel("largest forward speed reached (m/s)")
    b.set_ylabel("time to failure (s)")
    if series:
        a.legend(fontsize=8)
    for ax in (a, b):
        ax.set_xlabel("running frequency (Hz)")
        ax.grid(alpha=0.3)
    if note:
        fig.suptitle(note, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)


def sensitivity_map(ds: xr.Dataset, path: Path | None = None, statistic: str = "lift"):
    """Elasticities (theta / y) dy/dtheta of ``statistic`` over (frequency, height), a panel per
    parameter.

    An elasticity is the relative change of the statistic per relative change of the
    parameter (0.5: 1% more of the parameter gives 0.5% more lift); a parameter whose value is
    0 (the front-rear phase of a pace) gets the relative change per unit instead.  The dashed
    line is where the lift equals the weight.
    """
    names = derivative_names(ds, statistic)
    if not names or not {"frequency", "height"} <= set(ds.dims):
        raise ValueError("sensitivity_map needs derivatives over swept frequency and height")
    y, note = _first_of_other_axes(ds[statistic], {"frequency", "height"})
    cols = min(3, len(names))
    rows = -(-len(names) // cols)
    fig, axes = plt.subplots(
        rows, cols, figsize=(4.3 * cols, 3.5 * rows), squeeze=False, sharex=True, sharey=True
    )
    f, h = y["frequency"].values, y["height"].values * 1e3
    lift, _ = _first_of_other_axes(ds["lift"], {"frequency", "height"})
    for ax, name in zip(axes.flat, names, strict=False):
        d, _ = _first_of_other_axes(ds[name], {"frequency", "height"})
        key = d.attrs["parameter"]
        full, per_unit = elasticity(ds, name)
        e = (
            _first_of_other_axes(full, {"frequency", "height"})[0]
            .transpose("height", "frequency")
            .values
        )
        lim = np.nanmax(np.abs(e)) if np.isfinite(e).any() else 1.0
        mesh = ax.pcolormesh(_edges(f), _edges(h), e, cmap="RdBu_r", vmin=-lim, vmax=lim)
        fig.colorbar(mesh, ax=ax, shrink=0.85)
        carry = lift.transpose("height", "frequency").values
        weight = weight_at_first(ds)
        if np.nanmin(carry) < weight < np.nanmax(carry) and len(f) > 1 and len(h) > 1:
            ax.contour(f, h, carry, levels=[weight], colors="k", linestyles="--", linewidths=1)
        unit = d.attrs["units"].rsplit("/", 1)[-1]
        ax.set_title(
            f"relative change of {statistic} per {unit} of {key}"
            if per_unit
            else f"{statistic} elasticity to {key}",
            fontsize=9,
        )
    for ax in axes.flat[len(names) :]:
        ax.set_visible(False)
    for ax in axes[-1]:
        ax.set_xlabel("frequency (Hz)")
    for ax in axes[:, 0]:
        ax.set_ylabel("COM height (mm)")
    fig.suptitle(
        f"(theta / {statistic}) d {statistic} / d theta" + (f"; {note}" if note else ""),
        fontsize=10,
    )
    fig.tight_layout()
    return _save(fig, path)


def optimize_history(rows: list[tuple[int, float]], objective: str, path: Path | None = None):
    """The objective at each evaluation of ``wr-jax optimize``, one line per start."""
    fig, ax = plt.subplots(figsize=(5.5, 3.8))
    starts = sorted({s for s, _ in rows})
    for s in starts:
        v = [val for st, val in rows if st == s]
        ax.plot(np.arange(len(v)), v, "o-", ms=3, label=f"start {s}")
    ax.set_xlabel("evaluation (values and gradients)")
    ax.set_ylabel(objective)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def before_after(designs: dict, min_lift: float | None, path: Path | None = None):
    """Foot path (mechanism plane, pad radius as a bar) and lift vs frequency, before and after."""
    fig, (left, right) = plt.subplots(1, 2, figsize=(10, 4))
    for (label, d), color in zip(designs.items(), ("0.5", "C3"), strict=False):
        foot = d["foot"] * 1e3
        left.plot(
            -foot[:, 0],
            foot[:, 1],
            color=color,
            label=f"{label} (pad r = {d['radius'] * 1e3:.1f} mm)",
        )
        low = np.argmin(foot[:, 1])
        r = d["radius"] * 1e3
        left.plot([-foot[low, 0] - r, -foot[low, 0] + r], [foot[low, 1]] * 2, color=color, lw=3)
        right.plot(d["frequency"], d["lift"], "o-", ms=3, color=color, label=label)
    if min_lift is not None:
        right.axhline(min_lift, color="k", ls="--", lw=1, label=f"lift constraint {min_lift:.3f} N")
    left.set_aspect("equal")
    left.set_xlabel("forward of the crank axis (mm)")
    left.set_ylabel("below / above the crank axis (mm)")
    left.set_title("pad-centre path (the bar: pad diameter at the lowest point)", fontsize=9)
    right.set_xlabel("frequency (Hz)")
    right.set_ylabel("mean lift (N)")
    right.set_title("lift at the run height", fontsize=9)
    for ax in (left, right):
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    return _save(fig, path)


def _map_layout(da: xr.DataArray) -> tuple[str, str | None, list]:
    """(x dim, curve dim or None, footpads or [None]) of a map: height on x unless it has one
    value."""
    x = (
        "height"
        if "height" in da.dims and (da.sizes["height"] > 1 or "frequency" not in da.dims)
        else "frequency"
    )
    curve = next((d for d in ("frequency", "height") if d in da.dims and d != x), None)
    pads = list(da["footpad"].values) if "footpad" in da.dims else [None]
    return x, curve, pads


def _x_values(da: xr.DataArray, x: str) -> tuple[np.ndarray, str]:
    if x == "height":
        return da[x].values * 1e3, "COM height above the water (mm)"
    return da[x].values, "frequency (Hz)"


def uncertainty_band(ds: xr.Dataset, path: Path | None = None):
    """The nominal map with the drawn band (``uncertainty.band``) of the statistic, per footpad."""
    stat = ds.attrs["uncertainty_statistic"]
    keep = {"height", "frequency", "footpad"}
    nominal, note = _first_of_other_axes(ds[stat], keep)
    low, _ = _first_of_other_axes(ds[f"{stat}_low"], keep)
    high, _ = _first_of_other_axes(ds[f"{stat}_high"], keep)
    x, curve, pads = _map_layout(nominal)
    values = list(nominal[curve].values) if curve else [None]
    fig, axes = plt.subplots(
        1, len(pads), figsize=(5.2 * len(pads), 4.2), sharey=True, squeeze=False
    )
    colors = plt.cm.viridis(np.linspace(0, 0.95, len(values)))
    xs, xlabel = _x_values(nominal, x)
    for ax, pad in zip(axes[0], pads, strict=True):
        for color, v in zip(colors, values, strict=True):
            sel = {
                k: w for k, w in (("footpad", pad), (curve, v)) if k is not None and w is not None
            }
            ax.fill_between(
                xs, low.sel(sel).values, high.sel(sel).values, color=color, alpha=0.25, lw=0
            )
            label = (
                (f"{v:g} Hz" if curve == "frequency" else f"{v * 1e3:g} mm")
                if v is not None
                else "nominal"
            )
            ax.plot(xs, nominal.sel(sel).values, "o-", ms=3, color=color, label=label)
        if stat.startswith("lift"):
            ax.axhline(
                weight_at_first(ds),
                color="k",
                ls="--",
                lw=1,
                label=f"weight {weight_at_first(ds):.3f} N",
            )
        ax.set_xlabel(xlabel)
        ax.set_title(f"{pad} footpad" if pad is not None else stat)
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(
        f"{stat} ({ds[stat].attrs['units']}): nominal, {ds.attrs['uncertainty_band']:.0%} band"
    )
    axes[0][-1].legend(fontsize=8, ncol=2)
    fig.suptitle(
        f"drawn: {', '.join(ds['parameter'].values)}" + (f"; {note}" if note else ""), fontsize=9
    )
    fig.tight_layout()
    return _save(fig, path)


def sobol_indices(ds: xr.Dataset, path: Path | None = None):
    """Total (solid, with its bootstrap interval) and first-order (dashed) Sobol indices over the
    map's x axis."""
    keep = {"height", "frequency", "footpad", "parameter"}
    st, note = _first_of_other_axes(ds["ST"], keep)
    s1, _ = _first_of_other_axes(ds["S1"], keep)
    conf, _ = _first_of_other_axes(ds["ST_conf"], keep)
    x, curve, pads = _map_layout(st)
    if curve:  # one curve value only: the middle one
        mid = st[curve].values[len(st[curve]) // 2]
        st, s1, conf = (a.sel({curve: mid}) for a in (st, s1, conf))
        note = ", ".join(filter(None, [note, f"{curve} = {mid:g}"]))
    fig, axes = plt.subplots(
        1, len(pads), figsize=(5.2 * len(pads), 4.2), sharey=True, squeeze=False
    )
    xs, xlabel = _x_values(st, x)
    for ax, pad in zip(axes[0], pads, strict=True):
        sel = {"footpad": pad} if pad is not None else {}
        for j, name in enumerate(ds["parameter"].values):
            color = f"C{j}"
            t = st.sel({**sel, "parameter": name}).values
            c = conf.sel({**sel, "parameter": name}).values
            ax.fill_between(xs, t - c, t + c, color=color, alpha=0.15, lw=0)
            ax.plot(xs, t, "o-", ms=3, color=color, label=f"{name} (total)")
            ax.plot(xs, s1.sel({**sel, "parameter": name}).values, "--", color=color, lw=1)
        ax.set_xlabel(xlabel)
        ax.set_ylim(-0.05, 1.05)
        ax.set_title(f"{pad} footpad" if pad is not None else "Sobol indices")
        ax.grid(alpha=0.3)
    axes[0][0].set_ylabel(
        f"Sobol index of {ds.attrs['uncertainty_statistic']} (dashed: first order)"
    )
    axes[0][-1].legend(fontsize=7)
    if note:
        fig.suptitle(note, fontsize=9)
    fig.tight_layout()
    return _save(fig, path)
