"""The paper's single-window analyses as one self-describing dataset.

The contents are listed in the docstring of :mod:`workbench.analysis`.
"""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.analysis.config import KIND, AnalysisConfig
from workbench.analysis.figures import (
    Coords,
    RomFit,
    Variables,
    fig5_wind,
    fig6_table2_responses,
    fig9_singular_values,
    fig10_11_rom,
    fig12_17_forecasts,
    fig13_constant_kf,
    fig16_fixed_model,
    frequency_identification,
    natural_periods,
    rom_fit,
)
from workbench.data import load_record
from workbench.data.schema import DISPLACEMENTS, DT, INPUTS, STATES, units


def paper_analysis(config: AnalysisConfig | None = None, source=None) -> xr.Dataset:
    """Compute the single-window analyses of the paper (:mod:`workbench.analysis`).

    Parameters
    ----------
    config : AnalysisConfig, optional
        Windows and settings (default: the paper's).
    source : BuiltinSource or OpenFASTSource, optional
        Where the DLC1/DLC2 records come from (default: the built-in simulator).

    Returns
    -------
    xarray.Dataset
        The variables listed in the module docstring, with CF ``units``/``long_name``, the
        settings in the attributes (JSON) and ``result_kind = "paper_analysis"``.

    Raises
    ------
    ConfigError
        A window the records do not cover, or bad settings.
    """
    cfg = config or AnalysisConfig()
    dlcs = cfg.dlcs
    recs = {d: load_record(d, source) for d in dlcs}
    parts = [
        fig5_wind(recs, cfg),
        fig6_table2_responses(recs, cfg),
        frequency_identification(recs, cfg),
        fig9_singular_values(recs, cfg),
    ]
    fit = rom_fit(recs, cfg)
    parts += [
        fig10_11_rom(fit, cfg),
        fig13_constant_kf(fit, cfg),
        fig12_17_forecasts(recs, cfg),
        fig16_fixed_model(recs, cfg),
        natural_periods(source),
    ]
    coords: Coords = {"dlc": dlcs, "channel": list(DISPLACEMENTS), "row": list(STATES)}
    out: Variables = {}
    for c, v in parts:
        coords.update(c)
        out.update(v)
    ds = _dataset(coords, out, cfg)
    ds.attrs.update(_attrs(cfg, recs, fit))
    return ds


def _dataset(coords: Coords, out: Variables, cfg: AnalysisConfig) -> xr.Dataset:
    """The variables with CF units and long names, and the coordinates' attributes."""
    ds = xr.Dataset(coords=coords)
    for name, (dims, values, unit, long) in out.items():
        ds[name] = (dims, np.asarray(values, float), {"units": unit, "long_name": long})
    for name in ("response", "stat_mean", "stat_std", "rom_truth", "rom_pred"):
        ds[name].attrs["units"] = "see channel_units"
    for name in ("fc_truth", "fc_pred", "fixed_truth", "fixed_pred"):
        ds[name].attrs["units"] = "see channel_units"
    ds = ds.assign_coords(channel_units=("channel", [units(c) for c in DISPLACEMENTS]))
    ds["t_wind"].attrs.update(units="s", long_name="time")
    for c in ("t_resp", "t_rom", "t_fixed"):
        ds[c].attrs.update(units="s", long_name="simulation time")
    ds["f_fft"].attrs.update(units="rad/s", long_name="angular frequency")
    ds["f_welch"].attrs.update(units="rad/s", long_name="angular frequency")
    ds["height"].attrs.update(units="m", long_name="height above still water")
    ds["fc_horizon"].attrs.update(units="s", long_name="forecast horizon")
    ds["fc_step"].attrs.update(units="1", long_name=f"step after {cfg.forecast_start:.0f} s")
    return ds


def _attrs(cfg: AnalysisConfig, recs: Mapping[str, xr.Dataset], fit: RomFit) -> dict:
    """Provenance attributes; the structured ones (settings, cache keys, dropped inputs) as JSON."""
    r2 = recs[cfg.stochastic]
    settings = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}
    dropped = [n for n, d in zip(INPUTS, fit.model.dropped, strict=True) if d]
    return {
        "title": "the paper's single-window analyses (figures 5-17, Table 2)",
        "Conventions": "CF-1.10",
        "result_kind": KIND,
        "protocol": "clean simulated states, each window z-scored by its own mean and std",
        "settings": json.dumps(settings, default=str),
        "dt": DT,
        "source": str(r2.attrs.get("source", "")),
        "generator_version": str(r2.attrs.get("generator_version", "")),
        "record_cache_keys": json.dumps({d: recs[d].attrs.get("cache_key", "") for d in cfg.dlcs}),
        "rom_dropped_inputs": json.dumps(dropped),
        "workbench_version": __version__,
        "comment": str(recs[cfg.regular].attrs.get("comment", "")),
    }
