"""Derivative variables of a dataset: their names, units and descriptions, and elasticities.

A sweep with ``derivatives: [...]`` adds ``d_<statistic>_d_<parameter>`` for each statistic
its experiment differentiates (``Experiment.derivatives``) and each design parameter; the values
come from
``wr_jax.studies.sensitivity``, the labels from here (``output.results`` writes them).
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from wr_jax import config, experiments
from wr_jax.config import DESIGN_PARAMETERS, Config


def statistics(experiment: str) -> dict[str, tuple[str, str]]:
    """The statistics ``experiment`` differentiates: name -> (units, description)."""
    return experiments.get(experiment).derivatives


def value_of(cfg: Config, key: str) -> float:
    if key == "pullout_ratio":
        return float(cfg.water.footpads[cfg.run.footpad])
    return float(config.get(cfg, key))


def name_of(statistic: str, key: str) -> str:
    """The dataset variable of d statistic / d parameter: ``d_lift_d_radius``."""
    return f"d_{statistic}_d_{DESIGN_PARAMETERS[key][0]}"


def variables(cfg: Config) -> dict[str, tuple[str, str, dict]]:
    """The derivative variables a sweep of ``cfg`` adds: name -> (units, description,
    attributes)."""
    out = {}
    for stat, (units, desc) in statistics(cfg.experiment).items():
        for key in cfg.derivatives:
            short, p_units = DESIGN_PARAMETERS[key]
            unit = (
                units
                if p_units == "1"
                else f"{units if '/' not in units else f'({units})'}/{p_units}"
            )
            attrs: dict[str, object] = {"parameter": key, "statistic": stat}
            if key not in (
                "run.frequency",
                "run.height",
            ):  # the others' value at every point (not swept)
                attrs["parameter_value"] = value_of(cfg, key)
            out[name_of(stat, key)] = (
                unit,
                f"derivative of the {desc} with respect to {key} "
                "(forward-mode AD through the rollout)",
                attrs,
            )
    return out


def derivative_names(ds: xr.Dataset, statistic: str = "lift") -> list[str]:
    """The dataset's derivative variables of ``statistic`` (``wr_jax.studies.sensitivity``)."""
    return [str(n) for n, v in ds.data_vars.items() if v.attrs.get("statistic") == statistic]


def elasticity(ds: xr.Dataset, name: str) -> tuple[xr.DataArray, bool]:
    """(theta / y) dy/dtheta of the derivative variable ``name``, or (1 / y) dy/dtheta where theta
    is 0 (then True: a relative change per unit of the parameter)."""
    d = ds[name]
    key = d.attrs["parameter"]
    dim = {"run.frequency": "frequency", "run.height": "height"}.get(key)
    theta = d[dim] if dim in d.coords else d.attrs.get("parameter_value", 0.0)
    per_unit = bool(np.all(np.asarray(theta) == 0))
    return (1.0 if per_unit else theta) * d / ds[d.attrs["statistic"]], per_unit
