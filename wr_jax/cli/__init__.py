"""One command line: ``wr-jax {sweep,report,render,explore,optimize,uncertainty,plot,export,info} ...``.

Also ``python -m wr_jax``.  ``sweep``, ``report``, ``render``, ``explore``, ``optimize`` and
``uncertainty`` are ``python -m wr_jax.sweep``, ``wr_jax.report``, ``wr_jax.film``,
``wr_jax.explore``, ``wr_jax.optimize`` and ``wr_jax.uncertainty``;
``plot`` redraws an existing dataset's figures; ``export`` writes it as a tidy CSV (one row per
point, vector variables as one column per label); ``info`` prints versions, devices, the
compilation cache and the shipped configs.  Exit status 2 for input that cannot be used.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import PackageNotFoundError, version
from pathlib import Path


def _version() -> str:
    try:
        return version("wr_jax")
    except PackageNotFoundError:
        return "unknown"


def _dataset(path: str):
    from .config import ConfigError
    from .explore import read

    try:
        return read(path)
    except ConfigError as err:
        raise SystemExit(_error(str(err))) from None


def _error(msg: str) -> int:
    print(f"wr-jax: error: {msg}", file=sys.stderr)
    return 2


def plot(args) -> int:
    from .search import FIGURES, written_figures

    ds = _dataset(args.results)
    out = Path(args.out) if args.out else Path(args.results).parent
    out.mkdir(parents=True, exist_ok=True)
    draw = {name: f for name, f, _ in FIGURES[ds.attrs["experiment"]]}
    names = written_figures(ds)
    for name in names:
        draw[name](ds, out / name)
    print(f"wrote {out}/: " + (", ".join(names) or "no figure applies to this dataset"))
    return 0


def tidy(ds):
    """One row per point: the swept coordinates, then every variable (a column per label of an extra dim),
    coded variables (outcome, reason) by their names, and the weight the lift is compared with."""
    import numpy as np
    import pandas as pd

    point_dims = [d for d in ds["valid"].dims]
    columns = {}

    def series(da):  # a single point (a config without a sweep) has no index: one row
        return da.transpose(*point_dims).to_series() if point_dims else pd.Series([da.item()])

    for name, da in ds.data_vars.items():
        if not set(point_dims) <= set(da.dims) or name == "weight":
            continue  # scalars (weight: below) and the pendulum curves are not per point
        extra = [d for d in da.dims if d not in point_dims]
        if "flag_values" in da.attrs and not extra:  # CF flags: the code's meaning, as a name
            meanings = dict(zip(np.atleast_1d(da.attrs["flag_values"]).tolist(),
                                [m.replace("_", " ") for m in str(da.attrs["flag_meanings"]).split()], strict=True))
            columns[name] = series(da).map(meanings)
        elif not extra:
            columns[name] = series(da)
        elif len(extra) == 1:
            for label in da[extra[0]].values:
                columns[f"{name}[{label}]"] = series(da.sel({extra[0]: label}))
    frame = pd.DataFrame(columns)
    if "weight" in ds:  # a swept mass or gravity: each point's own
        w = ds["weight"]
        frame["weight_N"] = float(w) if w.ndim == 0 else series(w.broadcast_like(ds["valid"])).to_numpy()
    return frame.reset_index() if point_dims else frame


def export(args) -> int:
    ds = _dataset(args.results)
    out = Path(args.out) if args.out else Path(args.results).with_suffix(".csv")
    frame = tidy(ds)
    frame.to_csv(out, index=False)
    print(f"wrote {out}: {len(frame):,} rows x {frame.shape[1]} columns")
    return 0


def info(args) -> int:
    from . import compile_cache

    lines = [f"wr_jax {_version()}"]
    try:
        import jax
        import mujoco

        lines += [f"jax {jax.__version__}, mujoco {mujoco.__version__}, mujoco-mjx {version('mujoco-mjx')}",
                  f"devices: {', '.join(f'{d.platform}:{d.device_kind}' for d in jax.devices())}"]
    except Exception as err:  # an install problem is exactly what info should show
        lines.append(f"jax/mujoco not importable: {err}")
    where = compile_cache.cache_dir()
    lines.append(f"compilation cache: {where if where else 'off'} ({compile_cache.ENV} to change)")
    from .config import SHIPPED

    if SHIPPED.is_dir():
        lines.append(f"shipped configs ({SHIPPED}; give the name, e.g. 'wr-jax sweep lift'): "
                     + ", ".join(p.stem for p in sorted(SHIPPED.glob("*.yaml"))))
    print("\n".join(lines))
    return 0


def main(argv: list[str] | None = None) -> int:
    from . import interrupt

    with interrupt.handled("wr-jax"):  # before the heavy imports: a Ctrl-C is one line and exit 130
        return _main(sys.argv[1:] if argv is None else list(argv))


def _main(argv: list[str]) -> int:
    ap = argparse.ArgumentParser(prog="wr-jax", description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--version", action="version", version=f"wr_jax {_version()}")
    sub = ap.add_subparsers(dest="command",
                            metavar="{sweep,report,render,explore,optimize,uncertainty,plot,export,info}")
    sub.add_parser("sweep", help="run a sweep (python -m wr_jax.sweep; 'wr-jax sweep --help')", add_help=False)
    sub.add_parser("report", help="the validation report (python -m wr_jax.report)", add_help=False)
    sub.add_parser("render", help="a film of simulated points ('wr-jax render --help')", add_help=False)
    sub.add_parser("explore", help="an interactive HTML page of a results.nc ('wr-jax explore --help')",
                   add_help=False)
    sub.add_parser("optimize", help="gradient-based design ('wr-jax optimize --help')", add_help=False)
    sub.add_parser("uncertainty", help="Sobol indices and bands of the uncertain physics ('wr-jax uncertainty "
                   "--help')", add_help=False)
    p = sub.add_parser("plot", help="redraw the figures of a results.nc")
    p.add_argument("results")
    p.add_argument("--out", help="directory for the figures (default: beside the dataset)")
    e = sub.add_parser("export", help="write a results.nc as a tidy CSV")
    e.add_argument("results")
    e.add_argument("--out", help="CSV file (default: the dataset's name with .csv)")
    sub.add_parser("info", help="versions, devices, the compilation cache, the shipped configs")
    own = {"sweep": "sweep", "report": "report", "render": "film", "explore": "explore", "optimize": "optimize",
           "uncertainty": "uncertainty"}
    if argv and argv[0] in own:  # their own parsers take the rest as is
        from importlib import import_module

        module = own[argv[0]]
        return import_module(f".{module}", __package__).main(argv[1:])
    args = ap.parse_args(argv)
    if args.command is None:
        ap.print_help()
        return 2
    return {"plot": plot, "export": export, "info": info}[args.command](args)


if __name__ == "__main__":
    raise SystemExit(main())
