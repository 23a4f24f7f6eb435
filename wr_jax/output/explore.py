"""``wr-jax explore results.nc [--out explorer.html]``: one self-contained, interactive HTML page.

Plotly draws (its plotly.js, from the ``plotly`` package, is inlined: the page opens from disk
with no server and no network); ``explorer.js`` (beside this module) is the page's own code:
controls built from the dataset's axes, curves with a slider per other numeric axis and a
toggle per value of every categorical axis, a heat map over any two axes, parallel coordinates
with brushing and a table for sampled designs, and a point panel with the values, the command
that renders the point and its film where one exists in ``films/`` beside the dataset.

The page embeds the dataset as JSON: every per-point variable (vector variables as one entry
per label, as ``wr-jax export`` does) over the point axes, with units and CF flag meanings.
"""

from __future__ import annotations

import html
import json
import math
import os
from pathlib import Path

import numpy as np
import xarray as xr
import yaml

from wr_jax import experiments
from wr_jax.config import SHIPPED, grid


def _values(a) -> list:
    a = np.asarray(a)
    if (
        a.dtype == np.float32
    ):  # the shortest text that reads back as the same float32 (a smaller page)
        return [float(str(v)) if math.isfinite(v) else None for v in a.ravel()]
    if a.dtype.kind == "f":
        return [None if not math.isfinite(v) else float(v) for v in a.ravel().tolist()]
    if a.dtype.kind == "b":
        return [int(v) for v in a.ravel().tolist()]
    if a.dtype.kind in "iu":
        return [int(v) for v in a.ravel().tolist()]
    return [str(v) for v in a.ravel().tolist()]


def _axis(ds: xr.Dataset, name: str) -> dict:
    c = ds[name]
    return {
        "name": name,
        "units": c.attrs.get("units", ""),
        "numeric": c.dtype.kind in "fiu",
        "values": _values(c.values),
    }


def payload(ds: xr.Dataset, films_dir: Path | None = None) -> dict:
    """The dataset as the page's JSON: axes, per-point variables, the weight, the pendulum boundary,
    films."""
    point_dims = list(ds["valid"].dims)
    sampled = point_dims == ["sample"]
    axes = (
        [_axis(ds, str(c)) for c in ds.coords if ds[c].dims == ("sample",) and c != "sample"]
        if sampled
        else [_axis(ds, str(d)) for d in point_dims]
    )
    variables = []
    for name, da in ds.data_vars.items():
        if not set(point_dims) <= set(da.dims) or da.dtype.kind not in "fiub":
            continue
        extra = [d for d in da.dims if d not in point_dims]
        if len(extra) > 1:
            continue
        parts = (
            [(name, da)]
            if not extra
            else [(f"{name}[{lab}]", da.sel({extra[0]: lab})) for lab in da[extra[0]].values]
        )
        for label, part in parts:
            entry = {
                "name": label,
                "units": da.attrs.get("units", ""),
                "long_name": da.attrs.get("long_name", ""),
                "data": _values(part.transpose(*point_dims).values),
            }
            if "flag_values" in da.attrs:
                meanings = [
                    m.replace("_", " ") for m in str(da.attrs["flag_meanings"]).split()
                ]  # CF: space-separated
                entry["flags"] = dict(
                    zip(
                        (int(v) for v in np.atleast_1d(da.attrs["flag_values"])),
                        meanings,
                        strict=True,
                    )
                )
            variables.append(entry)
    cfg = yaml.safe_load(ds.attrs.get("config", "")) or {}
    name = cfg.get("name") or ds.attrs.get("name") or "sweep"
    out = {
        "title": ds.attrs.get("title", f"wr_jax {name}"),
        "experiment": ds.attrs["experiment"],
        "name": name,
        "sampled": sampled,
        "point_dims": point_dims,
        "axes": axes,
        "vars": variables,
        "defaults": _defaults(ds.attrs["experiment"], variables, axes),
        "weight": float(ds["weight"]) if "weight" in ds and ds["weight"].ndim == 0 else None,
        "films": {},
    }
    if "min_inertia" in ds and ds["min_inertia"].dims == ("frequency",):
        out["boundary"] = {
            "x": _values(ds["frequency"].values),
            "y": _values(ds["min_inertia"].values),
            "name": "pendulum minimum inertia (eq. 15)",
        }
    out["config_ref"] = name if (SHIPPED / f"{name}.yaml").is_file() else "CONFIG.yaml"
    if films_dir is not None and films_dir.is_dir():
        found = {
            p.stem: f"{films_dir.name}/{p.name}"
            for suffix in ("gif", "mp4")
            for p in sorted(films_dir.glob(f"*.{suffix}"))
        }  # an MP4 wins over a GIF of the same point
        out["films"] = {
            i: found[grid.slug(c)]
            for i, c in enumerate(_points(axes, sampled))
            if grid.slug(c) in found
        }
    return out


def _defaults(experiment: str, variables: list[dict], axes: list[dict]) -> tuple:
    """The experiment's default views; for another, its first variable over its first and last
    axes."""
    views = experiments.get(experiment).views
    if views:
        return views
    x, y = (
        (axes[0]["name"], axes[-1]["name"]) if axes else (None, None)
    )  # a single point has no axis
    return variables[0]["name"], x, variables[0]["name"], x, y


def _points(axes: list[dict], sampled: bool):
    """Each point's {axis: value}, in the order of the flat index the page uses (C order for
    grids)."""
    if sampled:
        yield from (
            {a["name"]: a["values"][i] for a in axes} for i in range(len(axes[0]["values"]))
        )
        return
    for index in np.ndindex(*(len(a["values"]) for a in axes)):
        yield {a["name"]: a["values"][k] for a, k in zip(axes, index, strict=True)}


def page(data: dict) -> str:
    """The whole HTML document: plotly.js, the data, the page's code, all inline."""
    from plotly.offline import get_plotlyjs

    app = (Path(__file__).with_name("explorer.js")).read_text()
    blob = json.dumps(data, separators=(",", ":"), allow_nan=False).replace("</", "<\\/")
    title = html.escape(data["title"])
    return f"""<!DOCTYPE html>
<html lang="en"><head><meta charset="utf-8"><title>{title}</title>
<style>
body {{ font: 14px system-ui, sans-serif; margin: 12px 20px; color: #222; }}
h1 {{ font-size: 20px; margin: 4px 0 10px; }} h2 {{ font-size: 16px; margin: 18px 0 6px; }}
.controls {{ display: flex; flex-wrap: wrap; gap: 6px 18px; align-items: center; margin: 6px 0; }}
.controls label {{ white-space: nowrap; }} .plot {{ width: 100%; height: 460px; }}
table {{ border-collapse: collapse; font-size: 12px; }}
td, th {{ border: 1px solid #ccc; padding: 2px 6px; }}
#point code {{ background: #f3f3f3; padding: 3px 6px; display: inline-block; }}
</style>
<script>{get_plotlyjs()}</script></head>
<body><h1>{title}</h1><div id="app"></div>
<script id="wr-data" type="application/json">{blob}</script>
<script>{app}</script></body></html>
"""


# A page embeds every point's variables (~36 numbers a point of a lift map): past this many points
# it grows beyond ~60 MB, which takes the building process gigabytes and a browser minutes.
MAX_POINTS = 100_000


def fits(ds: xr.Dataset) -> bool:
    """Whether a page of ``ds`` stays within ``MAX_POINTS``."""
    return int(ds["valid"].size) <= MAX_POINTS


def write(ds: xr.Dataset, out: Path, films_dir: Path | None = None) -> Path:
    """Write the explorer of ``ds`` to ``out`` (atomically: a finished file or none)."""
    from wr_jax.config import ConfigError

    if not fits(ds):
        raise ConfigError(
            f"explorer: {int(ds['valid'].size):,} points are more than a page holds "
            f"({MAX_POINTS:,}); "
            "explore a part of the dataset (a coarser sweep, or ds.isel(...) and "
            "wr_jax.output.explore.write)"
        )
    out = Path(out)
    partial = out.with_name(f".{out.name}.partial")
    try:
        partial.write_text(page(payload(ds, films_dir)))
        os.replace(partial, out)
    finally:
        partial.unlink(missing_ok=True)
    return out


def read(path: str | Path, lazy: bool = False) -> xr.Dataset:
    """A wr_jax results file (``lazy``: opened, its variables read on use), or ``ConfigError``
    saying why it is not one."""
    from wr_jax.config import ConfigError

    p = Path(path)
    if not p.exists():
        raise ConfigError(f"{str(path)!r} does not exist (give a results.nc written by a sweep)")
    if not p.is_file():
        raise ConfigError(f"{str(path)!r} is not a results file (a results.nc written by a sweep)")
    try:
        ds = (xr.open_dataset if lazy else xr.load_dataset)(p, engine="h5netcdf")
    except (OSError, ValueError) as err:
        raise ConfigError(f"{path}: not a netCDF dataset ({type(err).__name__})") from None
    if "experiment" not in ds.attrs or "valid" not in ds:
        raise ConfigError(
            f"{path}: not a wr_jax dataset (no 'experiment' attribute or 'valid' variable)"
        )
    return ds
