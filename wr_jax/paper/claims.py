"""The paper's claims beside ours: numbers computed from the report's datasets, verdicts from rules.

The first half measures (pure functions of datasets: minimum frequency, optima, equilibria,
gains, outcomes); the second builds the report's rows from them.

Every row has the paper's value, ours (a number computed in the run), a stated numeric rule
and the verdict the rule gives: ``agree``, ``partial`` or ``differ`` (``derived`` for a row
that follows from another and is not counted).  Nothing here is typed in: the measures come
from :func:`measures`, the verdicts from :func:`judge`.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import xarray as xr

from wr_jax.experiments import roll as roll_exp
from wr_jax.experiments import vertical as vertical_exp
from wr_jax.experiments.fixed import best_lift_frequency

WATER_VISCOSITY = 1.0e-3  # Pa s, water at 20 C (for the Reynolds number)
PAPER_I_MIN = 1.2e-3  # kg m^2, paper §VI

PAPER_BAND = (7.0, 12.0)  # Hz: the paper's running range, where its Fig. 4 curves lie


def judge(error: float, agree: float, partial: float | None = None) -> str:
    """Verdict of a non-negative error against the agree and partial limits (NaN: differ)."""
    if not math.isfinite(error):
        return "differ"
    if error <= agree:
        return "agree"
    if partial is not None and error <= partial:
        return "partial"
    return "differ"


def _rigid(lift: xr.Dataset, hydrostatic: str) -> xr.DataArray:
    return (
        lift["lift"]
        .sel({"footpad": "rigid", "water.hydrostatic": hydrostatic})
        .isel({"water.compliant_shape": 0})
    )  # the shape acts only on a folding pad


def optimum_heights(rigid: xr.DataArray) -> dict[float, float]:
    """Height (m) of the largest lift at each frequency; NaN where it is the lowest swept height."""
    h = rigid["height"].values
    out = {}
    for f in rigid["frequency"].values:
        i = int(np.nanargmax(rigid.sel(frequency=f).values))
        out[float(f)] = (
            float(h[i]) if i > 0 else math.nan
        )  # at the grid's edge: no interior optimum
    return out


def lower_equilibrium(rigid: xr.DataArray, weight: float) -> dict[float, float]:
    """Per frequency: the height (m) below the optimum where lift falls through the weight.

    Below it the lift is smaller than the weight and the body sinks further: an unstable
    equilibrium.  NaN where the best lift is below the weight, or where the lift stays above
    the weight down to the lowest swept height (no lower equilibrium in the grid).
    """
    h = rigid["height"].values
    out = {}
    for f in rigid["frequency"].values:
        y = rigid.sel(frequency=f).values
        top = int(np.nanargmax(y))
        out[float(f)] = math.nan
        if y[top] < weight:
            continue
        for i in range(top, 0, -1):
            if y[i - 1] < weight <= y[i]:
                out[float(f)] = float(
                    h[i - 1] + (weight - y[i - 1]) * (h[i] - h[i - 1]) / (y[i] - y[i - 1])
                )
                break
    return out


def compliant_gain(lift: xr.Dataset, hydrostatic: str, shape: str) -> xr.DataArray:
    """Compliant / rigid - 1 over (frequency, height) for one reading."""
    sel = {"water.hydrostatic": hydrostatic, "water.compliant_shape": shape}
    return (
        lift["lift"].sel({"footpad": "compliant", **sel})
        / lift["lift"].sel({"footpad": "rigid", **sel})
        - 1
    )


def heights_where(gain: xr.DataArray, target: float = 0.20, tol: float = 0.05) -> list[float]:
    """Heights (m) at which the gain is within target +- tol at every frequency of the paper's
    range."""
    band = gain.sel(frequency=slice(*PAPER_BAND))
    ok = (abs(band - target) <= tol).all("frequency")
    return [float(h) for h in band["height"].values[ok.values]]


def from_rest(
    height: xr.Dataset, h0: float, hydrostatic: str, footpad: str = "rigid", var: str = "outcome"
) -> xr.DataArray:
    """``var`` (the outcome code by default) per frequency of runs released at rest from ``h0``
    (m)."""
    sel = {"velocity": 0.0, "footpad": footpad, "water.hydrostatic": hydrostatic}
    return (
        height[var]
        .sel({k: v for k, v in sel.items() if k in height[var].dims})
        .sel(height=h0, method="nearest")
    )


def stable_above(roll: xr.Dataset, frequency: float, gait: str = "pace") -> float:
    """Smallest swept inertia from which every larger swept inertia is stable in 3-D (NaN if
    none): a run on its hull (``common.on_hull``) is not stable."""
    out = roll["outcome"].sel(gait=gait).sel(frequency=frequency, method="nearest")
    inertia = out["inertia"].values
    stable = out.values == roll_exp.STABLE
    best = math.nan
    for i in range(len(inertia) - 1, -1, -1):
        if not stable[i]:
            break
        best = float(inertia[i])
    return best


# --- the rows of the report's claims table -------------------------------------------------


def _fmt_mm(v: float) -> str:
    return "none" if not math.isfinite(v) else f"{v * 1e3:.0f} mm"


def _fmt_hz(v: float, lowest: float) -> str:
    """A minimum frequency; at the lowest swept one it is only a bound."""
    return f"<= {lowest:g} Hz (the lowest swept)" if v <= lowest else f"{v:.2f} Hz"


def _row(claim, paper, ours, rule, verdict, cause="", reading=""):
    return {
        "claim": claim,
        "reading": reading,
        "paper": paper,
        "ours": ours,
        "rule": rule,
        "verdict": verdict,
        "cause": cause,
    }


def lift_rows(lift: xr.Dataset, default: str, weight: float) -> tuple[list[dict], dict]:
    """Rows of the fixed-base claims for each hydrostatic reading (the default first) and their
    measures."""
    band = slice(*PAPER_BAND)
    measures: dict[str, dict[str, Any]] = {}
    for hyd in map(str, lift["water.hydrostatic"].values):
        rigid = _rigid(lift, hyd)
        measures[hyd] = {
            "f_min": best_lift_frequency(rigid, weight),
            "optimum": optimum_heights(rigid.sel(frequency=band)),
            "lower_equilibrium": lower_equilibrium(rigid.sel(frequency=band), weight),
            "best_7": float(rigid.sel(frequency=7.0, method="nearest").max()),
        }
    rows = []
    lowest = float(lift["frequency"].values.min())
    for hyd, m in measures.items():
        other = next((o for o in measures if o != hyd), None)
        tag = f"hydrostatic={hyd}" + (" (default)" if hyd == default else "")
        opt, lower = m["optimum"], m["lower_equilibrium"]
        in_range = [f for f, h in opt.items() if 0.050 - 1e-9 <= h <= 0.060 + 1e-9]
        found = [v for v in lower.values() if math.isfinite(v)]
        see = f"with hydrostatic={other}: " if other else ""
        rows += [
            _row(
                "~7 Hz is the minimum frequency at which rigid pads carry the weight (Fig. 4)",
                "7 Hz",
                f"{_fmt_hz(m['f_min'], lowest)} (best height; weight {weight:.3f} N)",
                "|ours - 7 Hz| <= 0.5 Hz agree, <= 1 Hz partial",
                judge(abs(m["f_min"] - 7.0), 0.5, 1.0),
                cause=f"best rigid lift at 7 Hz {m['best_7']:.3f} N; "
                f"{see}{_fmt_hz(measures[other]['f_min'], lowest)}"
                if other
                else "",
                reading=tag,
            ),
            _row(
                "the rigid lift has an interior optimum at each frequency of 7-12 Hz (Fig. 4), "
                "50-60 mm",
                "50-60 mm",
                "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in opt.items()),
                "all optima in 50-60 mm agree; at least half partial",
                judge(len(opt) - len(in_range), 0, len(opt) / 2),
                reading=tag,
            ),
            _row(
                "at 7 Hz the rigid lift peaks above the water, not at the lowest height (Fig. 4)",
                "interior",
                _fmt_mm(opt.get(7.0, math.nan)),
                "a maximum above the lowest swept height agrees",
                judge(0.0 if math.isfinite(opt.get(7.0, math.nan)) else math.inf, 0.0),
                cause=f"{see}{_fmt_mm(measures[other]['optimum'].get(7.0, math.nan))}"
                if other
                else "",
                reading=tag,
            ),
            _row(
                "below the optimum lies an unstable equilibrium: no recovery below about 40 mm "
                "(§V-B)",
                "40 mm",
                "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in lower.items()),
                "mean over the frequencies that have one within 10 mm of 40 mm agree, 20 mm "
                "partial",
                judge(abs(np.mean(found) * 1e3 - 40.0) if found else math.inf, 10.0, 20.0),
                cause="the lift stays above the weight down to the lowest swept height: no lower "
                "equilibrium"
                if not found
                else "",
                reading=tag,
            ),
        ]
    return rows, measures


def compliant_rows(
    lift: xr.Dataset, hydrostatic: str, default_shape: str
) -> tuple[list[dict], dict]:
    """The +20% row for each folded-pad shape, at the rigid optimum and where +20% holds."""
    rows, tables = [], {}
    rigid = _rigid(lift, hydrostatic).sel(frequency=slice(*PAPER_BAND))
    for shape in lift["water.compliant_shape"].values:
        shape = str(shape)
        gain = compliant_gain(lift, hydrostatic, shape)
        at_opt = [
            float(gain.sel(frequency=f, height=rigid.sel(frequency=f).idxmax("height")))
            for f in rigid["frequency"].values
        ]
        mean = float(np.mean(at_opt))
        where = heights_where(gain)
        tables[shape] = gain
        at = ", ".join(f"{h * 1e3:.0f}" for h in where) + " mm" if where else "no swept height"
        rows.append(
            _row(
                "compliant pads give about +20% lift (§IV-A, Fig. 4)",
                "+20%",
                f"{100 * mean:+.0f}% at the rigid optimum (mean of 7-12 Hz); +20 +- 5% at every "
                "7-12 Hz "
                f"at: {at}",
                "mean gain at the rigid optimum within 5 points of +20% agree, 15 points partial",
                judge(abs(100 * mean - 20), 5, 15),
                cause="the gain grows toward the water, where the rigid pad's pull-out loss grows; "
                f"+20% holds at {at}",
                reading=f"compliant_shape={shape}"
                + (" (default)" if shape == default_shape else ""),
            )
        )
    comp = (
        lift["lift"]
        .sel(
            {
                "footpad": "compliant",
                "water.hydrostatic": hydrostatic,
                "water.compliant_shape": default_shape,
            }
        )
        .sel(frequency=slice(*PAPER_BAND))
    )
    falling = int((comp.diff("height") < 0).all("height").sum())
    rows.append(
        _row(
            "compliant-pad lift keeps rising as the body nears the water (Fig. 4)",
            "monotone",
            f"monotone at {falling} of {comp.sizes['frequency']} frequencies",
            "monotone at every frequency of 7-12 Hz agree",
            judge(comp.sizes["frequency"] - falling, 0),
        )
    )
    return rows, tables


PAPER_LOW, PAPER_HIGH = 7.0, 12.0  # Hz: the window's edges the paper states (§V-B)
PAPER_NO_RETURN = (
    0.040  # m: "once the model submerges lower than the 40 mm level, it cannot recover"
)


def _nearest(table: dict[float, float], f: float) -> float:
    """``table``'s value at the swept frequency nearest ``f``."""
    return table[min(table, key=lambda k: abs(k - f))]


def window_measures(window: xr.Dataset, sel: dict, optimum: dict[float, float]) -> dict:
    """The window protocol's per-frequency counts under the readings ``sel`` (issue 34).

    A run starts **above the optimum** when its initial height exceeds the rigid lift's optimum at
    the nearest frequency of the lift map (``optimum``; the paper's 60 mm where the map has none
    there).  A frequency **converges** when every run started above the optimum, at every initial
    velocity, settles with the hull dry.  The **window** is the longest run of consecutive swept
    frequencies that converge; it has an **upper limit** when it ends below the highest swept
    frequency.  The **recovery height** at a frequency is the lowest initial height from which the
    body settles when released at rest.  Splashes and the highest COM count only runs started at
    rest or moving down: a body thrown up flies by its start, not by its legs.
    """
    here_sel = {k: v for k, v in {**sel, "footpad": "rigid"}.items() if k in window.dims}
    out, top = window["outcome"].sel(here_sel), window["max_height"].sel(here_sel)
    freqs = [float(f) for f in out["frequency"].values]
    per = {}
    for f in freqs:
        o_f = _nearest(optimum, f)
        o_f = o_f if math.isfinite(o_f) else 0.060
        here = out.sel(frequency=f)
        above = here.where(here["height"] > o_f + 1e-9, drop=True).values.ravel()
        rest = here.sel(velocity=0.0) if "velocity" in here.dims else here
        settled = rest["height"].values[rest.values == vertical_exp.SETTLED]
        # A flight of its own: started at rest or moving down (a body thrown up flies by its start).
        own = here.where(here["velocity"] <= 0, drop=True) if "velocity" in here.dims else here
        own_top = top.sel(frequency=f)
        own_top = (
            own_top.where(own_top["velocity"] <= 0, drop=True)
            if "velocity" in own_top.dims
            else own_top
        )
        per[f] = {
            "optimum": o_f,
            "runs": int(above.size),
            **{name: int((above == code).sum()) for code, name in vertical_exp.OUTCOMES.items()},
            "recovery": float(settled.min()) if settled.size else math.nan,
            "splashed_any": int((own.values == vertical_exp.SPLASHED).sum()),
            "highest": float(own_top.max()),
        }
    ok = [per[f]["runs"] > 0 and per[f]["settled"] == per[f]["runs"] for f in freqs]
    best: list[float] = []
    run: list[float] = []
    for f, good in zip(freqs, ok, strict=True):
        run = run + [f] if good else []
        best = run if len(run) > len(best) else best
    low = best[0] if best else math.nan
    upper = best[-1] if best and best[-1] < freqs[-1] else math.nan
    return {"per": per, "window": best, "low": low, "upper": upper, "frequencies": freqs}


def _counts(p: dict) -> str:
    parts = [f"{p[name]} {name}" for name in vertical_exp.OUTCOMES.values() if p[name]]
    return f"{', '.join(parts)} of {p['runs']}"


def _readings(window: xr.Dataset) -> list[dict]:
    """Every combination of the readings the window study sweeps (hydrostatic, cavity)."""
    dims = [d for d in ("water.hydrostatic", "water.cavity") if d in window.dims]
    combos: list[dict[str, str]] = [{}]
    for d in dims:
        combos = [{**c, d: str(v)} for c in combos for v in window[d].values]
    return combos


def _tag(sel: dict, defaults: dict) -> str:
    text = ", ".join(f"{k.split('.')[1]}={v}" for k, v in sel.items())
    return text + (" (default)" if all(defaults.get(k) == v for k, v in sel.items()) else "")


def vertical_rows(
    window: xr.Dataset, lift: xr.Dataset, defaults: dict, reach: float
) -> tuple[list[dict], dict]:
    """The window protocol's rows: the window under every reading; the recovery height and the
    splash under each cavity reading with the default hydrostatic one.  ``defaults``: config key ->
    the default reading."""
    rows, measures = [], {}
    for sel in _readings(window):
        hyd = sel.get("water.hydrostatic", defaults["water.hydrostatic"])
        m = window_measures(window, sel, optimum_heights(_rigid(lift, hyd)))
        reading = _tag(sel, defaults)
        measures[reading] = m
        per, low, upper, fs = m["per"], m["low"], m["upper"], m["frequencies"]
        span = f"{low:g}-{m['window'][-1]:g} Hz" if m["window"] else "no frequency"
        cause = []
        below = [f for f in fs if math.isfinite(low) and f < low]
        if below:
            cause.append(
                f"at {below[-1]:g} Hz, of the runs started above the optimum: "
                f"{_counts(per[below[-1]])}"
            )
        if m["window"] and not math.isfinite(upper):
            cause.append(f"no upper limit up to {fs[-1]:g} Hz: " + _flights(per, fs[-3:], reach))
        elif m["window"]:
            f1 = next(f for f in fs if f > upper)
            cause.append(f"at {f1:g} Hz, of the runs started above the optimum: {_counts(per[f1])}")
        err = abs(low - PAPER_LOW)
        up_err = 0.0 if not math.isfinite(upper) else abs(upper - PAPER_HIGH)
        excess = max(err - 1.0, up_err - 2.0, 0.0) if math.isfinite(low) else math.inf
        rows.append(
            _row(
                "7-12 Hz is the range that converges to a steady height; too low a frequency sinks "
                "(§V-B)",
                "7-12 Hz",
                "converges from every start above the optimum (initial velocities "
                f"{_list(window, 'velocity')} m/s) "
                f"at {span}"
                + (
                    f"; upper limit {upper:g} Hz"
                    if math.isfinite(upper)
                    else f"; no upper limit to {fs[-1]:g} Hz"
                    if m["window"]
                    else ""
                ),
                "lowest converging frequency within 1 Hz of 7 Hz and an upper limit, if the model "
                "has one, within "
                "2 Hz of 12 Hz agree; each within 1 Hz more partial",
                judge(excess, 0.0, 1.0),
                cause="; ".join(cause),
                reading=reading,
            )
        )
        if hyd != defaults["water.hydrostatic"]:
            continue
        band = [f for f in fs if PAPER_BAND[0] <= f <= PAPER_BAND[1]]
        rec = [per[f]["recovery"] for f in band]
        lowest = float(window["height"].values.min())
        found = [r for r in rec if math.isfinite(r)]
        at_lowest = [
            f for f, r in zip(band, rec, strict=True) if math.isfinite(r) and abs(r - lowest) < 1e-9
        ]
        rows.append(
            _row(
                "once the model submerges lower than the 40 mm level, it cannot recover (§V-B)",
                "40 mm",
                "lowest initial height (at rest) that settles: "
                + "; ".join(f"{f:g} Hz: {_fmt_mm(r)}" for f, r in zip(band, rec, strict=True)),
                "mean over the 7-12 Hz frequencies that recover within 10 mm of 40 mm agree, 20 mm "
                "partial",
                judge(
                    abs(float(np.mean(found)) - PAPER_NO_RETURN) * 1e3 if found else math.inf,
                    10.0,
                    20.0,
                ),
                cause=(
                    f"the body recovers from the lowest swept start ({lowest * 1e3:.0f} mm: the "
                    "hull "
                    f"{(lowest - _hull_depth(window)) * 1e3:.0f} mm above the water) at "
                    + ", ".join(f"{f:g}" for f in at_lowest)
                    + " Hz"
                )
                if at_lowest
                else "",
                reading=reading,
            )
        )
        splash = {f: per[f]["splashed_any"] for f in fs}
        high = [f for f in fs if f > PAPER_HIGH and splash[f]]
        inside = [f for f in band if splash[f]]
        rows.append(
            _row(
                "above 12 Hz the body can fly and splash back into the water, submerging (§V-B)",
                "> 12 Hz",
                "runs started at rest or moving down that flew, then sank: "
                + (", ".join(f"{f:g} Hz: {n}" for f, n in splash.items() if n) or "none"),
                "splashes above 12 Hz and none at 7-12 Hz agree; above 12 Hz and some at 7-12 Hz "
                "partial",
                "agree" if high and not inside else ("partial" if high else "differ"),
                cause=""
                if high
                else (
                    "splashes only at " + ", ".join(f"{f:g}" for f in inside) + " Hz"
                    if inside
                    else _flights(per, fs, reach)
                ),
                reading=reading,
            )
        )
    return rows, measures


def _flights(per: dict, fs: list[float], reach: float) -> str:
    """How high the runs started at rest or moving down rose at ``fs``, against the water's
    reach."""
    top = max(per[f]["highest"] for f in fs)
    at = max(fs, key=lambda f: per[f]["highest"])
    if top <= reach:
        return (
            f"no run rises past the {reach * 1e3:.0f} mm from which no pad reaches the water "
            "(highest COM "
            f"{top * 1e3:.0f} mm, at {at:g} Hz)"
        )
    return (
        f"runs fly past the {reach * 1e3:.0f} mm from which no pad reaches the water (up to "
        f"{top * 1e3:.0f} mm, "
        f"at {at:g} Hz) and land without sinking"
    )


def _list(ds: xr.Dataset, dim: str) -> str:
    return ", ".join(f"{v:g}" for v in ds[dim].values) if dim in ds.dims else "0"


def _hull_depth(ds: xr.Dataset) -> float:
    return float(_config(ds)["robot"]["hull"]["depth"])


def _not_conservative_cause(
    roll: xr.Dataset, i_min: xr.DataArray, conservative: list[float], reach: float
) -> str:
    """Why the 3-D body capsizes above the pendulum bound where it does (pace): how high its start
    throws it.

    The pendulum's water spring acts only while the pads are in the water; a run whose COM passes
    ``reach`` has every pad out of it, and nothing opposes the roll the first strokes gave it.
    """
    pace = roll.sel(gait="pace")
    start = float(_config(roll)["run"]["height"])
    parts = []
    for f in roll["frequency"].values:
        above = pace.sel(frequency=f).where(
            pace["inertia"] >= float(i_min.sel(frequency=f)), drop=True
        )
        bad = above.where(above["outcome"] != roll_exp.STABLE, drop=True)
        if float(f) in conservative or not bad.sizes.get("inertia", 0):
            continue
        steady = float(above["height_mean"].max())
        parts.append(
            f"at {f:g} Hz the runs that fail above the bound rise to "
            f"{float(bad['max_height'].max()) * 1e3:.0f} mm from the {start * 1e3:.0f} mm start "
            f"(steady height {steady * 1e3:.0f} mm), past the {reach * 1e3:.0f} mm from which no "
            "pad "
            f"reaches the water, for up to {float(bad['air_time'].max()) * 1e3:.0f} ms: the roll "
            "the first "
            "strokes gave grows unopposed (the vertical coupling)"
        )
    ok = pace.where(pace["frequency"].isin(conservative), drop=True)
    if parts and ok.sizes.get("frequency", 0):
        parts.append(
            f"at {', '.join(f'{f:g}' for f in conservative)} Hz no run rises past "
            f"{float(ok['max_height'].max()) * 1e3:.0f} mm; check: python -m wr_jax.sweep "
            "configs/roll.yaml "
            "--set run.height=0.08 (a start near the steady height)"
        )
    return "; ".join(parts)


def _on_hull_note(roll: xr.Dataset, i_min: xr.DataArray) -> str:
    """How many pace runs at or above the pendulum bound rode on their hull (not stable)."""
    pace = roll["outcome"].sel(gait="pace")
    above = pace["inertia"] >= i_min.reindex(frequency=pace["frequency"], method="nearest")
    n = int(((pace == roll_exp.ON_HULL) & above).sum())
    return f"; {n} run{'s' if n != 1 else ''} at or above the bound on the hull" if n else ""


def roll_rows(
    roll: xr.Dataset, moment: float, moment_peak: float, reach: float
) -> tuple[list[dict], dict]:
    """Roll moment, the minimum inertia by our criterion and by the paper's readings, the 3-D
    runs."""
    proto = float(
        roll["roll_inertia_assembled"].sel(inertia=3.99e-5, method="nearest").values.ravel()[0]
    )
    i_min = roll["min_inertia"]
    table = roll["min_inertia_reading"]
    f_ends = [float(roll["frequency"].values.min()), float(roll["frequency"].values.max())]
    both = {}
    for reading in table["reading"].values:
        for unit in table["roll_unit"].values:
            v = table.sel(reading=reading, roll_unit=unit).sel(frequency=f_ends).values
            both[str(reading), str(unit)] = v
    repro = [
        f"{r} ({u})" for (r, u), v in both.items() if np.all(np.abs(v / PAPER_I_MIN - 1) <= 0.2)
    ]
    pace = roll.sel(gait="pace")
    proto7 = pace.sel(inertia=3.99e-5, method="nearest").sel(frequency=7.0, method="nearest")
    cap, proto_roll = int(proto7["outcome"]), math.degrees(float(proto7["roll_max"]))
    heavy = (
        pace["roll_amplitude"]
        .sel(inertia=PAPER_I_MIN, method="nearest")
        .sel(frequency=7.0, method="nearest")
    )
    amp_deg = math.degrees(float(heavy))
    ours_range = f"{float(i_min.min()):.2e}-{float(i_min.max()):.2e} kg m^2"
    three_d = {float(f): stable_above(roll, float(f)) for f in roll["frequency"].values}
    # Conservative at f: every swept inertia at or above the pendulum bound is stable in 3-D.
    outcome = pace["outcome"]
    conservative = [
        float(f)
        for f in roll["frequency"].values
        if (
            outcome.sel(frequency=f).where(
                outcome["inertia"] >= float(i_min.sel(frequency=f)), drop=True
            )
            == roll_exp.STABLE
        ).all()
    ]
    rows = [
        _row(
            "mean water roll moment ~3.59e-2 N m (prototype, pace)",
            "3.59e-2 N m",
            f"{moment:.2e} N m mean |M| (peak {moment_peak:.2e}) at 7 Hz, 50 mm",
            "within 15% agree, 30% partial",
            judge(abs(moment / 3.59e-2 - 1), 0.15, 0.30),
        ),
        _row(
            "roll acceleration > 900 rad/s^2 (the moment row over the roll inertia)",
            "> 900 rad/s^2",
            f"{moment / 3.99e-5:.0f} rad/s^2 on 3.99e-5 kg m^2 (Table I); {moment / proto:.0f} on "
            "the 3-D "
            f"prototype's assembled {proto:.2e}",
            "follows from the moment row",
            "derived",
        ),
        _row(
            "~1.2e-3 kg m^2 roll inertia needed for stability (§VI, Fig. 9)",
            "1.2e-3 kg m^2",
            f"{ours_range} at {f_ends[0]:g}-{f_ends[1]:g} Hz (f_max of four legs with pull-out, "
            "roll Hz vs running Hz)",
            "within 20% of 1.2e-3 at both ends of the range agree",
            judge(float(np.max(np.abs(i_min.sel(frequency=f_ends).values / PAPER_I_MIN - 1))), 0.2),
            cause=("readings that give 1.2e-3 +- 20% at both frequencies: " + ", ".join(repro))
            if repro
            else "no reading in the table below gives 1.2e-3 +- 20% at both frequencies",
        ),
        _row(
            "the prototype (3.99e-5 kg m^2) is unstable in roll (§VI)",
            "unstable",
            f"3-D, pace, 7 Hz: {roll_exp.OUTCOMES[cap]}, largest |roll| {proto_roll:.1f} deg in "
            f"{float(proto7['sim_time']):.2f} s",
            "capsized, or |roll| past the pendulum's 30 deg design limit before the run ended, "
            "agrees",
            judge(0.0 if cap == roll_exp.CAPSIZED or proto_roll > 30.0 else math.inf, 0.0),
        ),
        _row(
            "with 1.2e-3 kg m^2 the roll stays within about +-6 deg (Fig. 10)",
            "+-6 deg",
            f"+-{amp_deg:.1f} deg (3-D, pace, 7 Hz)",
            "amplitude <= 6.6 deg (6 deg + 10%) agree, <= 9 deg partial",
            judge(max(amp_deg - 6.6, 0.0), 0.0, 9.0 - 6.6),
        ),
        _row(
            "the pendulum bound is conservative: the 3-D robot is stable above it (§VI)",
            "stable above",
            "; ".join(
                f"{f:g} Hz: pendulum {float(i_min.sel(frequency=f)):.2e}, 3-D stable from {s:.2e}"
                for f, s in three_d.items()
            )
            + " (pace; the swept inertias)"
            + _on_hull_note(roll, i_min),
            "every swept inertia at or above the pendulum bound stable in 3-D, at every frequency, "
            "agrees; "
            "at some frequencies partial",
            judge(len(three_d) - len(conservative), 0, len(three_d) - 1),
            cause=_not_conservative_cause(roll, i_min, conservative, reach),
        ),
    ]
    return rows, {
        "readings": both,
        "reproduce": repro,
        "three_d": three_d,
        "prototype_assembled": proto,
    }


def claims(cfgs: dict, ds: dict, fig3: dict) -> tuple[list[dict], dict]:
    """Every claim row (readings beside the defaults) and the measures behind them."""
    lift, w = ds["lift"], cfgs["lift"].water
    weight = float(lift.attrs["weight_N"])
    rows, m_lift = lift_rows(lift, w.hydrostatic, weight)
    comp, gains = compliant_rows(lift, w.hydrostatic, w.compliant_shape)
    vert, m_vert = vertical_rows(
        ds["window"],
        lift,
        {"water.hydrostatic": w.hydrostatic, "water.cavity": w.cavity},
        _reach(cfgs["window"]),
    )
    at7 = {
        "footpad": "rigid",
        "water.hydrostatic": w.hydrostatic,
        "water.compliant_shape": w.compliant_shape,
    }
    rm = lift["roll_moment_abs_mean"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    rm_max = lift["roll_moment_max"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    roll, m_roll = roll_rows(ds["roll"], float(rm), float(rm_max), _reach(cfgs["roll"]))
    d = 2 * w.radius
    re_mean, re_peak = (
        w.density * fig3[k] * d / WATER_VISCOSITY for k in ("mean_speed", "max_speed")
    )
    re_row = _row(
        "Reynolds number 7.2e4 at 7 Hz (§IV-B)",
        "7.2e4",
        f"{re_mean:.1e} at the mean pad speed {fig3['mean_speed']:.2f} m/s, {re_peak:.1e} at the "
        "peak "
        f"{fig3['max_speed']:.2f} m/s (d = {d * 100:.0f} cm, mu = 1.0e-3 Pa s); the paper's value "
        "is "
        f"{7.2e4 * WATER_VISCOSITY / (w.density * d):.2f} m/s",
        "the paper's value within [mean, peak] agrees (the paper does not say which speed)",
        judge(0.0 if re_mean <= 7.2e4 <= re_peak else math.inf, 0.0),
    )
    measures = {
        "lift": m_lift,
        "gain": gains,
        "vertical": m_vert,
        "roll": m_roll,
        "weight": weight,
        "roll_moment": float(rm),
        "reynolds": (re_mean, re_peak),
    }
    pitch_row, m_pitch = pitch_rows(ds["pitch"])
    measures["pitch"] = m_pitch
    return rows + comp + vert + [re_row] + roll + [pitch_row], measures


def _reach(cfg) -> float:
    from wr_jax.physics.model import reach

    return reach(cfg)


def _config(ds: xr.Dataset) -> dict:
    import yaml

    return yaml.safe_load(ds.attrs["config"])


def _span(values: np.ndarray, fmt: str) -> str:
    """'a-b' of the finite values, or 'a' where they are one number at ``fmt``."""
    lo, hi = (format(float(f(values)), fmt) for f in (np.nanmin, np.nanmax))
    return lo if lo == hi else f"{lo}-{hi}"


def pitch_rows(pitch: xr.Dataset) -> tuple[dict, dict]:
    """§VII "the pitch motion of the robot is unstable": the Table I robot in heave and pitch, 7-12
    Hz."""
    from wr_jax.experiments import pitch as pitch_exp

    codes = pitch["outcome"].values.ravel()
    over = np.isin(codes, [pitch_exp.NOSE_DOWN, pitch_exp.NOSE_UP])
    steady = codes == pitch_exp.STEADY
    f = pitch["frequency"].values
    t = pitch["failure_time"].values.ravel()
    names = sorted({pitch_exp.OUTCOMES[int(c)] for c in codes[over]})
    on_hull = pitch["outcome"] == pitch_exp.ON_HULL
    hull = on_hull.values.ravel()
    hull_f = sorted({float(v) for v in pitch["frequency"].broadcast_like(on_hull).values[on_hull]})
    trim = np.degrees(pitch["pitch_mean"].values[on_hull.values])
    others = (
        [
            f"{int(hull.sum())} {'rides' if hull.sum() == 1 else 'ride'} on the hull (at "
            f"{', '.join(f'{v:g}' for v in hull_f)} Hz, trimmed {_span(trim, '.0f')} deg nose up)"
        ]
        if hull.any()
        else []
    )
    others += [
        f"{int((codes == k).sum())} {name}"
        for k, name in pitch_exp.OUTCOMES.items()
        if k in (pitch_exp.SANK, pitch_exp.DIVERGED, pitch_exp.STEADY) and (codes == k).any()
    ]
    ours = (
        f"{int(over.sum())} of {codes.size} runs at {f.min():g}-{f.max():g} Hz pitch over"
        + (
            f" ({', '.join(names)}) in {np.nanmin(t):.3f}-{np.nanmax(t):.3f} s"
            if over.any()
            else ""
        )
        + (f"; {'; '.join(others)}" if others else "")
        + f"; from rest and level (limit {_config(pitch)['pitch']['limit_angle']:g} deg)"
    )
    # A run on its hull has not pitched over, but it does not run level on its legs either.
    verdict = "agree" if over.all() else "partial" if not steady.any() else "differ"
    row = _row(
        "pitch is unstable (§VII)",
        "unstable (no number)",
        ours,
        "every run of the Table I robot at the paper's frequencies pitches over agrees; none "
        "steady (the others on the hull: the hull in the water in the run's last "
        "vertical.settle_cycles + 1 cycles, or sunk) partial; a steady run differs",
        verdict,
        "the drive's reaction torque and the thrust below the COM both pitch it nose up "
        "(python -m wr_jax pitch-model)",
    )
    return row, {
        "pitched_over": int(over.sum()),
        "on_hull": int(hull.sum()),
        "runs": int(codes.size),
        "failure_time": (float(np.nanmin(t)), float(np.nanmax(t)))
        if over.any()
        else (math.nan, math.nan),
    }
