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

import numpy as np
import xarray as xr

from .experiments import roll as roll_exp
from .experiments import vertical as vertical_exp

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
    return lift["lift"].sel({"footpad": "rigid", "water.hydrostatic": hydrostatic}).isel(
        {"water.compliant_shape": 0})  # the shape acts only on a folding pad


def best_lift_frequency(rigid: xr.DataArray, weight: float) -> float:
    """Lowest frequency (Hz, linear between swept ones) at which the best height carries the weight."""
    return first_crossing(rigid["frequency"].values, rigid.max("height").values, weight)


def first_crossing(f, best, weight: float) -> float:
    """Lowest ``f`` (linear between samples) at which ``best`` reaches ``weight``; f[0] if it starts
    above, NaN if never."""
    for i in range(len(f)):
        if best[i] >= weight:
            if i == 0:
                return float(f[0])
            return float(f[i - 1] + (weight - best[i - 1]) * (f[i] - f[i - 1]) / (best[i] - best[i - 1]))
    return math.nan


def optimum_heights(rigid: xr.DataArray) -> dict[float, float]:
    """Height (m) of the largest lift at each frequency; NaN where it is the lowest swept height."""
    h = rigid["height"].values
    out = {}
    for f in rigid["frequency"].values:
        i = int(np.nanargmax(rigid.sel(frequency=f).values))
        out[float(f)] = float(h[i]) if i > 0 else math.nan  # at the grid's edge: no interior optimum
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
                out[float(f)] = float(h[i - 1] + (weight - y[i - 1]) * (h[i] - h[i - 1]) / (y[i] - y[i - 1]))
                break
    return out


def compliant_gain(lift: xr.Dataset, hydrostatic: str, shape: str) -> xr.DataArray:
    """Compliant / rigid - 1 over (frequency, height) for one reading."""
    sel = {"water.hydrostatic": hydrostatic, "water.compliant_shape": shape}
    return lift["lift"].sel(footpad="compliant", **sel) / lift["lift"].sel(footpad="rigid", **sel) - 1


def heights_where(gain: xr.DataArray, target: float = 0.20, tol: float = 0.05) -> list[float]:
    """Heights (m) at which the gain is within target +- tol at every frequency of the paper's range."""
    band = gain.sel(frequency=slice(*PAPER_BAND))
    ok = (np.abs(band - target) <= tol).all("frequency")
    return [float(h) for h in band["height"].values[ok.values]]


def from_rest(height: xr.Dataset, h0: float, hydrostatic: str, footpad: str = "rigid",
              var: str = "outcome") -> xr.DataArray:
    """``var`` (the outcome code by default) per frequency of runs released at rest from ``h0`` (m)."""
    sel = {"velocity": 0.0, "footpad": footpad, "water.hydrostatic": hydrostatic}
    return height[var].sel({k: v for k, v in sel.items() if k in height[var].dims}).sel(
        height=h0, method="nearest")


def stable_above(roll: xr.Dataset, frequency: float, gait: str = "pace") -> float:
    """Smallest swept inertia from which every larger swept inertia is stable in 3-D (NaN if none)."""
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
    return {"claim": claim, "reading": reading, "paper": paper, "ours": ours, "rule": rule, "verdict": verdict,
            "cause": cause}


def lift_rows(lift: xr.Dataset, default: str, weight: float) -> tuple[list[dict], dict]:
    """Rows of the fixed-base claims for each hydrostatic reading (the default first) and their measures."""
    band = slice(*PAPER_BAND)
    measures = {}
    for hyd in map(str, lift["water.hydrostatic"].values):
        rigid = _rigid(lift, hyd)
        measures[hyd] = {"f_min": best_lift_frequency(rigid, weight),
                         "optimum": optimum_heights(rigid.sel(frequency=band)),
                         "lower_equilibrium": lower_equilibrium(rigid.sel(frequency=band), weight),
                         "best_7": float(rigid.sel(frequency=7.0, method="nearest").max())}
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
            _row("~7 Hz is the minimum frequency at which rigid pads carry the weight (Fig. 4)", "7 Hz",
                 f"{_fmt_hz(m['f_min'], lowest)} (best height; weight {weight:.3f} N)",
                 "|ours - 7 Hz| <= 0.5 Hz agree, <= 1 Hz partial", judge(abs(m["f_min"] - 7.0), 0.5, 1.0),
                 cause=f"best rigid lift at 7 Hz {m['best_7']:.3f} N; {see}{_fmt_hz(measures[other]['f_min'], lowest)}"
                 if other else "", reading=tag),
            _row("the rigid lift has an interior optimum at each frequency of 7-12 Hz (Fig. 4), 50-60 mm", "50-60 mm",
                 "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in opt.items()),
                 "all optima in 50-60 mm agree; at least half partial",
                 judge(len(opt) - len(in_range), 0, len(opt) / 2), reading=tag),
            _row("at 7 Hz the rigid lift peaks above the water, not at the lowest height (Fig. 4)", "interior",
                 _fmt_mm(opt.get(7.0, math.nan)), "a maximum above the lowest swept height agrees",
                 judge(0.0 if math.isfinite(opt.get(7.0, math.nan)) else math.inf, 0.0),
                 cause=f"{see}{_fmt_mm(measures[other]['optimum'].get(7.0, math.nan))}" if other else "",
                 reading=tag),
            _row("below the optimum lies an unstable equilibrium: no recovery below about 40 mm (§V-B)", "40 mm",
                 "; ".join(f"{f:g} Hz: {_fmt_mm(h)}" for f, h in lower.items()),
                 "mean over the frequencies that have one within 10 mm of 40 mm agree, 20 mm partial",
                 judge(abs(np.mean(found) * 1e3 - 40.0) if found else math.inf, 10.0, 20.0),
                 cause="the lift stays above the weight down to the lowest swept height: no lower equilibrium"
                 if not found else "", reading=tag),
        ]
    return rows, measures


def compliant_rows(lift: xr.Dataset, hydrostatic: str, default_shape: str) -> tuple[list[dict], dict]:
    """The +20% row for each folded-pad shape, at the rigid optimum and where +20% holds."""
    rows, tables = [], {}
    rigid = _rigid(lift, hydrostatic).sel(frequency=slice(*PAPER_BAND))
    for shape in lift["water.compliant_shape"].values:
        shape = str(shape)
        gain = compliant_gain(lift, hydrostatic, shape)
        at_opt = [float(gain.sel(frequency=f, height=rigid.sel(frequency=f).idxmax("height")))
                  for f in rigid["frequency"].values]
        mean = float(np.mean(at_opt))
        where = heights_where(gain)
        tables[shape] = gain
        at = ", ".join(f"{h * 1e3:.0f}" for h in where) + " mm" if where else "no swept height"
        rows.append(_row("compliant pads give about +20% lift (§IV-A, Fig. 4)", "+20%",
                         f"{100 * mean:+.0f}% at the rigid optimum (mean of 7-12 Hz); +20 +- 5% at every 7-12 Hz "
                         f"at: {at}",
                         "mean gain at the rigid optimum within 5 points of +20% agree, 15 points partial",
                         judge(abs(100 * mean - 20), 5, 15),
                         cause="the gain grows toward the water, where the rigid pad's pull-out loss grows; "
                         f"+20% holds at {at}",
                         reading=f"compliant_shape={shape}" + (" (default)" if shape == default_shape else "")))
    comp = lift["lift"].sel({"footpad": "compliant", "water.hydrostatic": hydrostatic,
                             "water.compliant_shape": default_shape}).sel(frequency=slice(*PAPER_BAND))
    falling = int((comp.diff("height") < 0).all("height").sum())
    rows.append(_row("compliant-pad lift keeps rising as the body nears the water (Fig. 4)", "monotone",
                     f"monotone at {falling} of {comp.sizes['frequency']} frequencies",
                     "monotone at every frequency of 7-12 Hz agree", judge(comp.sizes["frequency"] - falling, 0)))
    return rows, tables


def vertical_rows(height: xr.Dataset, default: str) -> tuple[list[dict], dict]:
    """From rest at 70 mm: which frequencies settle and which sink, per hydrostatic reading."""
    rows, measures = [], {}
    h0 = 0.07
    for hyd in height["water.hydrostatic"].values:
        hyd = str(hyd)
        out = from_rest(height, h0, hyd)
        steady = from_rest(height, h0, hyd, var="steady_height")
        freqs = out["frequency"].values
        settled = [float(f) for f, o in zip(freqs, out.values, strict=True) if o == vertical_exp.SETTLED]
        sank = [float(f) for f, o in zip(freqs, out.values, strict=True) if o == vertical_exp.SANK]
        measures[hyd] = {"settled": settled, "sank": sank}
        low = min(settled) if settled else math.nan
        rows.append(_row("7-12 Hz is the range that converges to a steady height; too low a frequency sinks (§V-B)",
                         "7-12 Hz",
                         f"from rest at {h0 * 1e3:.0f} mm: settles at "
                         + ", ".join(f"{f:g} Hz ({float(steady.sel(frequency=f)) * 1e3:.0f} mm)" for f in settled)
                         + f"; sinks at {', '.join(f'{f:g}' for f in sank) or 'none'} Hz",
                         "lowest settling frequency within 1 Hz of 7 Hz agree (our model has no upper limit: no "
                         "cavity collapse), within 2 Hz partial", judge(abs(low - 7.0), 1.0, 2.0),
                         cause="below 7 Hz the free body settles low, where the pads stay submerged through most of "
                         "the stroke" if low < 6.0 else "",
                         reading=f"hydrostatic={hyd}" + (" (default)" if hyd == default else "")))
    return rows, measures


def roll_rows(roll: xr.Dataset, moment: float, moment_peak: float) -> tuple[list[dict], dict]:
    """Roll moment, the minimum inertia by our criterion and by the paper's readings, the 3-D runs."""
    proto = float(roll["roll_inertia_assembled"].sel(inertia=3.99e-5, method="nearest").values.ravel()[0])
    i_min = roll["min_inertia"]
    table = roll["min_inertia_reading"]
    f_ends = [float(roll["frequency"].values.min()), float(roll["frequency"].values.max())]
    both = {}
    for reading in table["reading"].values:
        for unit in table["roll_unit"].values:
            v = table.sel(reading=reading, roll_unit=unit).sel(frequency=f_ends).values
            both[str(reading), str(unit)] = v
    repro = [f"{r} ({u})" for (r, u), v in both.items() if np.all(np.abs(v / PAPER_I_MIN - 1) <= 0.2)]
    pace = roll.sel(gait="pace")
    proto7 = pace.sel(inertia=3.99e-5, method="nearest").sel(frequency=7.0, method="nearest")
    cap, proto_roll = int(proto7["outcome"]), math.degrees(float(proto7["roll_max"]))
    heavy = pace["roll_amplitude"].sel(inertia=PAPER_I_MIN, method="nearest").sel(frequency=7.0, method="nearest")
    amp_deg = math.degrees(float(heavy))
    ours_range = f"{float(i_min.min()):.2e}-{float(i_min.max()):.2e} kg m^2"
    three_d = {float(f): stable_above(roll, float(f)) for f in roll["frequency"].values}
    # Conservative at f: every swept inertia at or above the pendulum bound is stable in 3-D.
    outcome = pace["outcome"]
    conservative = [float(f) for f in roll["frequency"].values
                    if (outcome.sel(frequency=f).where(outcome["inertia"] >= float(i_min.sel(frequency=f)), drop=True)
                        == roll_exp.STABLE).all()]
    rows = [
        _row("mean water roll moment ~3.59e-2 N m (prototype, pace)", "3.59e-2 N m",
             f"{moment:.2e} N m mean |M| (peak {moment_peak:.2e}) at 7 Hz, 50 mm",
             "within 15% agree, 30% partial", judge(abs(moment / 3.59e-2 - 1), 0.15, 0.30)),
        _row("roll acceleration > 900 rad/s^2 (the moment row over the roll inertia)", "> 900 rad/s^2",
             f"{moment / 3.99e-5:.0f} rad/s^2 on 3.99e-5 kg m^2 (Table I); {moment / proto:.0f} on the 3-D "
             f"prototype's assembled {proto:.2e}", "follows from the moment row", "derived"),
        _row("~1.2e-3 kg m^2 roll inertia needed for stability (§VI, Fig. 9)", "1.2e-3 kg m^2",
             f"{ours_range} at {f_ends[0]:g}-{f_ends[1]:g} Hz (f_max of four legs with pull-out, "
             "roll Hz vs running Hz)",
             "within 20% of 1.2e-3 at both ends of the range agree", judge(
                 float(np.max(np.abs(i_min.sel(frequency=f_ends).values / PAPER_I_MIN - 1))), 0.2),
             cause=("readings that give 1.2e-3 +- 20% at both frequencies: " + ", ".join(repro)) if repro
             else "no reading in the table below gives 1.2e-3 +- 20% at both frequencies"),
        _row("the prototype (3.99e-5 kg m^2) is unstable in roll (§VI)", "unstable",
             f"3-D, pace, 7 Hz: {roll_exp.OUTCOMES[cap]}, largest |roll| {proto_roll:.1f} deg in "
             f"{float(proto7['sim_time']):.2f} s",
             "capsized, or |roll| past the pendulum's 30 deg design limit before the run ended, agrees",
             judge(0.0 if cap == roll_exp.CAPSIZED or proto_roll > 30.0 else math.inf, 0.0)),
        _row("with 1.2e-3 kg m^2 the roll stays within about +-6 deg (Fig. 10)", "+-6 deg",
             f"+-{amp_deg:.1f} deg (3-D, pace, 7 Hz)", "amplitude <= 6.6 deg (6 deg + 10%) agree, <= 9 deg partial",
             judge(max(amp_deg - 6.6, 0.0), 0.0, 9.0 - 6.6)),
        _row("the pendulum bound is conservative: the 3-D robot is stable above it (§VI)", "stable above",
             "; ".join(f"{f:g} Hz: pendulum {float(i_min.sel(frequency=f)):.2e}, 3-D stable from {s:.2e}"
                       for f, s in three_d.items()) + " (pace; the swept inertias)",
             "every swept inertia at or above the pendulum bound stable in 3-D, at every frequency, agrees; "
             "at some frequencies partial", judge(len(three_d) - len(conservative), 0, len(three_d) - 1),
             cause=("not conservative at " + ", ".join(f"{f:g}" for f in three_d if f not in conservative)
                    + " Hz: the 3-D body capsizes above the bound there") if len(conservative) < len(three_d)
             else ""),
    ]
    return rows, {"readings": both, "reproduce": repro, "three_d": three_d, "prototype_assembled": proto}


def claims(cfgs: dict, ds: dict, fig3: dict) -> tuple[list[dict], dict]:
    """Every claim row (readings beside the defaults) and the measures behind them."""
    lift, w = ds["lift"], cfgs["lift"].water
    weight = float(lift.attrs["weight_N"])
    rows, m_lift = lift_rows(lift, w.hydrostatic, weight)
    comp, gains = compliant_rows(lift, w.hydrostatic, w.compliant_shape)
    vert, m_vert = vertical_rows(ds["height"], w.hydrostatic)
    at7 = {"footpad": "rigid", "water.hydrostatic": w.hydrostatic, "water.compliant_shape": w.compliant_shape}
    rm = lift["roll_moment_abs_mean"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    rm_max = lift["roll_moment_max"].sel(at7).sel(frequency=7.0, height=0.05, method="nearest")
    roll, m_roll = roll_rows(ds["roll"], float(rm), float(rm_max))
    d = 2 * w.radius
    re_mean, re_peak = (w.density * fig3[k] * d / WATER_VISCOSITY for k in ("mean_speed", "max_speed"))
    re_row = _row("Reynolds number 7.2e4 at 7 Hz (§IV-B)", "7.2e4",
                  f"{re_mean:.1e} at the mean pad speed {fig3['mean_speed']:.2f} m/s, {re_peak:.1e} at the peak "
                  f"{fig3['max_speed']:.2f} m/s (d = {d * 100:.0f} cm, mu = 1.0e-3 Pa s); the paper's value is "
                  f"{7.2e4 * WATER_VISCOSITY / (w.density * d):.2f} m/s",
                  "the paper's value within [mean, peak] agrees (the paper does not say which speed)",
                  judge(0.0 if re_mean <= 7.2e4 <= re_peak else math.inf, 0.0))
    measures = {"lift": m_lift, "gain": gains, "vertical": m_vert, "roll": m_roll, "weight": weight,
                "roll_moment": float(rm), "reynolds": (re_mean, re_peak)}
    pitch_row, m_pitch = pitch_rows(ds["pitch"])
    measures["pitch"] = m_pitch
    return rows + comp + vert + [re_row] + roll + [pitch_row], measures


def _config(ds: xr.Dataset) -> dict:
    import yaml

    return yaml.safe_load(ds.attrs["config"])


def pitch_rows(pitch: xr.Dataset) -> tuple[dict, dict]:
    """§VII "the pitch motion of the robot is unstable": the Table I robot in heave and pitch, 7-12 Hz."""
    from .experiments import pitch as pitch_exp

    codes = pitch["outcome"].values.ravel()
    over = np.isin(codes, [pitch_exp.NOSE_DOWN, pitch_exp.NOSE_UP])
    f = pitch["frequency"].values
    t = pitch["failure_time"].values.ravel()
    names = sorted({pitch_exp.OUTCOMES[int(c)] for c in codes})
    ours = (f"{int(over.sum())} of {codes.size} runs at {f.min():g}-{f.max():g} Hz pitch over ({', '.join(names)}), "
            + (f"in {np.nanmin(t):.3f}-{np.nanmax(t):.3f} s" if over.any() else "none in the run")
            + f" from rest and level (limit {_config(pitch)['pitch']['limit_angle']:g} deg)")
    row = _row("pitch is unstable (§VII)", "unstable (no number)", ours,
               "agree if every run of the Table I robot at the paper's frequencies pitches over",
               judge(float((~over).sum()), 0.0),
               "the drive's reaction torque and the thrust below the COM both pitch it nose up "
               "(python -m wr_jax.pitch_model)")
    return row, {"pitched_over": int(over.sum()), "runs": int(codes.size),
                 "failure_time": (float(np.nanmin(t)), float(np.nanmax(t))) if over.any() else (math.nan, math.nan)}
