"""Time to a first result: cold and warm compiles, import and ``--help`` time, in child processes.

    python -m benchmarks.compile [--baseline REV] [--soft] [--repeat N] [--case NAME] [--report]
        [--out FILE]

Cases: the lift map, a 1-point sweep, a small roll sweep (three kinds of program: its own, the
fixed-base run behind f_max, a trajectory) and a 1-point sweep with two derivatives (the
derivative program's compile shows in the wall times only).  Cold: a fresh, empty cache directory
(``WR_JAX_CACHE_DIR``: JAX's compiled programs and our exported ones); warm: a second process
over the same cache.  Compile times are the dataset's own ``compile_s`` (trace, export and XLA
compile, or the cache reads); the bit-identity of the two datasets (every float variable) is
checked.  ``--baseline REV`` runs the same cases on REV's ``wr_jax/`` and ``configs/`` (git
archive), interleaved with this tree's (one run, same machine: the ratios are what to read on a
noisy CPU); ``--soft`` runs the same cases on this tree with ``--set backend=mjx-soft`` (the
soft-loop engine), interleaved likewise; ``--repeat N`` keeps the best of N of each figure.
``--report`` adds the cold wall time of ``python -m wr_jax report --quick`` (a fresh cache each run;
issue 14's ≤ 90 s).
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr

from .files import extract, write_result
from .scale import sweep

ROOT = Path(__file__).resolve().parents[1]
ONE_POINT = "sim: {warmup_cycles: 0.5, average_cycles: 1}\nsweep: {frequency: [9.0]}\n"
# A roll sweep needs three kinds of program (its own, the fixed-base run behind f_max, a
# trajectory): search.compile_ahead compiles them side by side.
ROLL = (
    "experiment: roll\nroll: {max_time: 1.0, transient: 0.5, trajectories: [{inertia: 1.2e-3}]}\n"
    "sweep: {frequency: [7.0, 12.0], inertia: [3.99e-5, 1.2e-3]}\n"
)
# Derivatives: a second program (values and tangents) after the sweep's; its compile is not in
# the dataset's compile_s, so the wall times are what show it (warm: read back, not traced).
DERIVATIVES = ONE_POINT + "derivatives: [height, radius]\n"
CASES = {
    "lift map": "configs/lift.yaml",
    "1-point sweep": ONE_POINT,
    "roll sweep": ROLL,
    "derivative sweep": DERIVATIVES,
}  # a path, or YAML text


def cold_and_warm(config: str, work: Path, tree: Path = ROOT, args: tuple = ()) -> dict:
    """Run ``config`` (with CLI ``args``) twice in fresh processes of ``tree`` over one new cache:
    compile, wall, lift."""
    env = {"WR_JAX_CACHE_DIR": str(work / "cache")}
    out = {}
    for run in ("cold", "warm"):
        r = sweep(config, work / run, *args, env=env, cwd=tree)
        ds = xr.load_dataset(work / run / "results.nc", engine="h5netcdf")
        out[run] = {
            "compile_s": float(ds.attrs["compile_s"]),
            "wall_s": r["wall_s"],
            "cache_entries": len(list((work / "cache").glob("*-cache"))),
            "program_files": len(list((work / "cache" / "programs").glob("*.jaxexport"))),
        }
        out[run + "_data"] = {k: v.values for k, v in ds.data_vars.items() if v.dtype.kind == "f"}
    cold, warm = out.pop("cold_data"), out.pop("warm_data")
    out["bit_identical"] = cold.keys() == warm.keys() and all(
        np.array_equal(cold[k], warm[k], equal_nan=True) for k in cold
    )
    out["lift"] = cold.get("lift")
    return out


def _wall(cmd: list[str], cwd: Path, env: dict | None = None) -> float:
    t = time.perf_counter()
    subprocess.run(
        cmd,
        check=True,
        capture_output=True,
        cwd=cwd,
        env=None if env is None else {**os.environ, **env},
    )
    return time.perf_counter() - t


def quick_report(work: Path, tree: Path = ROOT) -> dict:
    """Wall seconds of a cold ``python -m wr_jax report --quick`` (a fresh, empty cache), and its
    studies' simulated seconds (their datasets' ``run_s``)."""
    wall = _wall(
        [sys.executable, "-m", "wr_jax", "report", "--quick", "--out", str(work / "report")],
        tree,
        {"WR_JAX_CACHE_DIR": str(work / "cache")},
    )
    run_s = sum(
        float(xr.load_dataset(f, engine="h5netcdf").attrs["run_s"])
        for f in (work / "report").glob("*/results.nc")
    )
    return {"wall_s": wall, "run_s": run_s}


def _best(runs: list[dict]) -> dict:
    """The best (smallest) of each figure over repeated runs; identical only if every run was."""
    return {
        "cold": {k: min(r["cold"][k] for r in runs) for k in runs[0]["cold"]},
        "warm": {k: min(r["warm"][k] for r in runs) for k in runs[0]["warm"]},
        "bit_identical": all(r["bit_identical"] for r in runs),
        "lift": runs[0]["lift"],
        "repeats": len(runs),
    }


SOFT = ("--set", "backend=mjx-soft")


def run(
    baseline: str | None = None,
    repeat: int = 1,
    log=print,
    report: bool = False,
    cases: list[str] | None = None,
    soft: bool = False,
) -> dict:
    cases = cases or list(CASES)
    res = {"python": sys.version.split()[0], "trees": {}, "cases": cases}
    with tempfile.TemporaryDirectory() as tmp:
        work = Path(tmp)
        trees = {"this tree": ROOT}
        if baseline:
            trees = {f"baseline {baseline}": extract(baseline, work / "baseline"), **trees}
        if soft:  # the soft-loop engine first: the ratios read this tree's default over it
            trees = {"this tree, mjx-soft": ROOT, **trees}
        args = {label: SOFT if label.endswith("mjx-soft") else () for label in trees}
        files = {}
        for case in cases:  # YAML text into a file; a path as it is
            files[case] = (
                CASES[case]
                if CASES[case].endswith(".yaml")
                else str(work / f"{case}.yaml".replace(" ", "_"))
            )
            if files[case] != CASES[case]:
                Path(files[case]).write_text(CASES[case])
        runs: dict = {label: {case: [] for case in cases} for label in trees}
        for case in cases:
            for r in range(repeat):
                for label, tree in trees.items():  # interleaved: both trees see the same machine
                    log(f"compile: {case}, {label}, run {r + 1}/{repeat}")
                    where = work / f"{label}-{case}-{r}".replace(" ", "_")
                    runs[label][case].append(cold_and_warm(files[case], where, tree, args[label]))
        reports: dict = {label: [] for label in trees}
        for r in range(repeat if report else 0):
            for label, tree in trees.items():
                if args[label]:  # the report runs the default engine
                    continue
                log(f"compile: quick report, {label}, run {r + 1}/{repeat}")
                reports[label].append(
                    quick_report(work / f"{label}-report-{r}".replace(" ", "_"), tree)
                )
        for label, tree in trees.items():
            res["trees"][label] = {case: _best(runs[label][case]) for case in cases}
            if args[label]:  # the same tree's process times: measured once
                continue
            if reports[label]:
                res["trees"][label]["quick_report"] = {
                    "wall_s": [x["wall_s"] for x in reports[label]],
                    "run_s": [x["run_s"] for x in reports[label]],
                }
            res["trees"][label]["import_s"] = min(
                _wall([sys.executable, "-c", "import wr_jax"], tree) for _ in range(3)
            )
            res["trees"][label]["help_s"] = min(
                _wall([sys.executable, "-m", "wr_jax.sweep", "--help"], tree) for _ in range(3)
            )
    if len(res["trees"]) == 2 and "lift map" in cases:  # the two float32 lift maps apart
        a, b = (res["trees"][k]["lift map"]["lift"] for k in res["trees"])
        res["lift_max_rel_diff"] = float(np.nanmax(np.abs(a - b) / np.abs(b)))
    for t in res["trees"].values():
        for case in cases:
            t[case]["lift"] = None  # not for the JSON
    return res


def table(res: dict) -> str:
    cases = res["cases"]
    lines = [
        "| tree | case | cold compile (s) | warm compile (s) | cold wall (s) | warm wall (s) | "
        "bit-identical |",
        "|---|---|---|---|---|---|---|",
    ]
    for label, t in res["trees"].items():
        for case in cases:
            r = t[case]
            same = "yes" if r["bit_identical"] else "NO"
            lines.append(
                f"| {label} | {case} | {r['cold']['compile_s']:.1f} | {r['warm']['compile_s']:.2f} "
                "| "
                f"{r['cold']['wall_s']:.1f} | {r['warm']['wall_s']:.1f} | {same} |"
            )
    if len(res["trees"]) == 2:
        (first, a), (second, b) = res["trees"].items()
        for case in cases:
            cold, warm = (
                b[case][k]["compile_s"] / a[case][k]["compile_s"] for k in ("cold", "warm")
            )
            wall = b[case]["cold"]["wall_s"] / a[case]["cold"]["wall_s"]
            lines.append(
                f"\n{case}: {second} / {first} = {cold:.2f} (cold compile), {warm:.2f} (warm), "
                f"{wall:.2f} (cold wall)"
            )
        if "lift_max_rel_diff" in res:
            lines.append(
                f"the two lift maps differ by at most {res['lift_max_rel_diff']:.1e} relative"
            )
    for label, t in res["trees"].items():
        if "quick_report" in t:
            q = t["quick_report"]
            lines.append(
                f"\n{label}: python -m wr_jax report --quick, cold: "
                + ", ".join(f"{w:.1f} s" for w in q["wall_s"])
                + " wall (its studies simulated "
                + ", ".join(f"{x:.1f}" for x in q["run_s"])
                + " s)"
            )
    if len(res["trees"]) == 2 and all("quick_report" in t for t in res["trees"].values()):
        (_, a), (_, b) = res["trees"].items()
        best = [min(t["quick_report"]["wall_s"]) for t in (b, a)]
        lines.append(f"quick report, this tree / baseline = {best[0] / best[1]:.2f} (best of each)")
    for label, t in res["trees"].items():
        if "import_s" not in t:
            continue
        lines.append(
            f"\n{label}: import wr_jax {t['import_s']:.2f} s; "
            f"python -m wr_jax.sweep --help {t['help_s']:.2f} s (best of 3, fresh processes)"
        )
    reps = {r[c]["repeats"] for r in res["trees"].values() for c in cases}
    lines.append(f"(best of {max(reps)} run(s) each)")
    return "\n".join(lines)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        prog="benchmarks.compile",
        description=__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    ap.add_argument(
        "--baseline",
        metavar="REV",
        help="also measure git revision REV (extracted with git archive)",
    )
    ap.add_argument(
        "--soft",
        action="store_true",
        help="also run this tree's soft-loop engine (backend mjx-soft)",
    )
    ap.add_argument(
        "--repeat", type=int, default=1, help="runs of each case; the best is kept (default 1)"
    )
    ap.add_argument(
        "--case",
        action="append",
        choices=list(CASES),
        help="a case to run (repeatable; default: all)",
    )
    ap.add_argument(
        "--report",
        action="store_true",
        help="also time a cold `python -m wr_jax report --quick` (~1.5 min a run)",
    )
    ap.add_argument("--out", help="JSON file (default benchmarks/results/compile-<time>.json)")
    args = ap.parse_args(argv)
    res = run(
        args.baseline,
        max(args.repeat, 1),
        log=lambda m: print(m, file=sys.stderr, flush=True),
        report=args.report,
        cases=args.case,
        soft=args.soft,
    )
    print(table(res))
    write_result(res, args.out, "compile")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
