"""The spectral and fatigue table: band-power errors and damage-equivalent load ratios.

Beyond the paper's RMSE, what a turbine engineer judges a digital twin by: does the estimate
carry the truth's power in each frequency band, and the truth's fatigue load? Reads the
results' ``psd_band_error`` and ``del_ratio`` (:func:`workbench.estimate.scores.spectral_scores`)
at the base setting; nothing is simulated or estimated.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.report.document import Table
from workbench.report.inputs import PAPER_COMMAND, Inputs, MissingInput
from workbench.report.select import LABELS, at, base, describe_base

#: The channel of the band-power columns: the tower top (the paper's largest error source).
CHANNEL = "TTDspFA"
#: The channels of the DEL-ratio columns (those of the results that hold a ratio).
DEL_COLUMNS = ("TTDspFA", "PtfmPitch", "PtfmSurge")


def spectral_table(inp: Inputs) -> Table:
    """Per estimator: mean |PSD band error| of TTDspFA per band and mean DEL ratios.

    Parameters
    ----------
    inp : Inputs
        Report inputs (results with ``psd_band_error`` and ``del_ratio``).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall",), "spectral table")
    if "psd_band_error" not in res or "del_ratio" not in res:  # results of an earlier version
        raise MissingInput(
            "the spectral and fatigue metrics need results written by this version "
            f"(psd_band_error, del_ratio); run `{PAPER_COMMAND}` again"
        )
    b = base(res)
    ds = at(res, b)
    err = abs(ds["psd_band_error"].sel(variable=CHANNEL))
    ratio = ds["del_ratio"]
    dels = [v for v in DEL_COLUMNS if np.isfinite(ratio.sel(variable=v)).any()]
    bands = [str(v) for v in ds["band"].values]
    rows = []
    for e in map(str, ds["estimator"].values):
        row = [LABELS.get(e, e)] + [_mean(err.sel(estimator=e, band=k)) for k in bands]
        rows.append(row + [_mean(ratio.sel(estimator=e, variable=v)) for v in dels])
    n = int(np.atleast_1d(ds["sample"].values).size)
    return Table(
        "spectral",
        f"Spectral and fatigue metrics at {describe_base(b) if b else 'the results'} "
        f"(means over {n} sample{'s' if n != 1 else ''})",
        ["estimator"]
        + [f"{CHANNEL} |PSD error| {_band(ds, k)}" for k in bands]
        + [f"DEL ratio {v}" for v in dels],
        rows,
        _note(ds),
        digits=3,
    )


def _mean(da: xr.DataArray) -> float:
    """Mean over the samples where the value is a number (NaN if none is)."""
    v = np.asarray(da.values, float).ravel()
    v = v[np.isfinite(v)]
    return float(v.mean()) if v.size else float("nan")


def _band(ds: xr.Dataset, name: str) -> str:
    """``low (0.005-0.05 Hz)`` from the band coordinates."""
    if "band_lo" not in ds.coords:
        return name
    sel = ds.sel(band=name)
    return f"{name} ({float(sel['band_lo']):g}-{float(sel['band_hi']):g} Hz)"


def _note(ds: xr.Dataset) -> str:
    attrs = ds["del_ratio"].attrs
    return (
        "The PSD error of a band is (P_est - P_truth) / P_truth, P the power of the segment's "
        "periodogram in the band, shown as the mean of its magnitude: 0 = the estimate carries "
        "the truth's power there, 1 = it is off by as much as the truth holds. The low band "
        "holds the platform resonances (surge/sway ~135 s, pitch/roll ~28 s), which a 40 s "
        "segment resolves in one or two frequency bins only (an empty cell: the segment is "
        "too short to resolve it at all). The DEL ratio is the damage-equivalent load of the "
        "estimate over the truth's (rainflow counting, Woehler exponent m = "
        f"{float(attrs.get('wohler_exponent', np.nan)):g}, N_eq = the segment's duration in "
        "seconds): 1 = "
        "the estimate carries the truth's fatigue load; < 1 = it underestimates it, e.g. by "
        "smoothing the load cycles away, which would make a fatigue budget from the digital "
        "twin unsafe; > 1 = it adds cycles of its own (sensor noise passed through). Means "
        "over the samples where the estimate is a number; the signed errors of every channel "
        "are the results' psd_band_error."
    )
