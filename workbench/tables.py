"""Rich tables of results (shared by ``python -m workbench`` and ``python -m workbench.runs``).

Each table puts our numbers beside the paper's (:mod:`workbench.reference`).
"""

from __future__ import annotations

import numpy as np


def results_table(ds) -> object:
    """The Table-4-like rich table of one sample's result."""
    from rich.table import Table

    from workbench.reference import paper

    t4 = paper()["table4"]
    prim = ds.attrs["primary_filter"]
    sample = str(ds["sample"].values[0])
    r = ds["rmse"].sel(sample=sample)
    tab = Table(
        title=f"{sample} ({str(ds['dlc'].values[0])}): RMSE in normalized units - "
        f"{ds.attrs['protocol']} protocol, rank {ds.attrs['rank']}, "
        f"L = {ds.attrs['window']}, {prim}"
    )
    for col in (
        "variable",
        "Measure",
        "DMD prior",
        "Kalman",
        "Kalman/Measure",
        "paper S6 Measure",
        "paper DMD",
        "paper Kalman",
    ):
        tab.add_column(col, justify="left" if col == "variable" else "right")
    for v in t4["order"]:
        pr = t4["rows"][v]
        meas, dmd, kal = (
            float(r.sel(estimator=mm, variable=v)) for mm in ("measure", "dmd_prior", prim)
        )
        tab.add_row(
            v,
            f"{meas:.4f}",
            f"{dmd:.4f}",
            f"{kal:.4f}",
            f"{kal / meas:.3f}",
            f"{pr['measure']:.4f}",
            f"{pr['dmd']:.4f}",
            f"{pr['kalman']:.4f}",
        )
    o = ds["rmse_overall"].sel(sample=sample)
    pr = t4["rows"]["Overall"]
    for group, label in (("displacements", "Overall (8)"), ("all", "Overall (16)")):
        meas, dmd, kal = (
            float(o.sel(estimator=mm, group=group)) for mm in ("measure", "dmd_prior", prim)
        )
        paper_cols = (
            (f"{pr['measure']:.4f}", f"{pr['dmd']:.4f}", f"{pr['kalman']:.4f}")
            if group == "displacements"
            else ("", "", "")
        )
        tab.add_row(
            label,
            f"{meas:.4f}",
            f"{dmd:.4f}",
            f"{kal:.4f}",
            f"{kal / meas:.3f}",
            *paper_cols,
            style="bold",
        )
    return tab


def samples_table(ds) -> object:
    """The Table-3-like rich table of a job over several samples (overall RMSE per sample)."""
    from rich.table import Table

    from workbench.reference import paper

    t3 = paper()["table3"]["rows"]
    prim = ds.attrs["primary_filter"]
    o = ds["rmse_overall"].sel(group="displacements")
    tab = Table(
        title=f"{ds.sizes['sample']} samples: overall RMSE (8 displacement channels, normalized) "
        f"- {ds.attrs['protocol']} protocol, rank {ds.attrs['rank']}, "
        f"L = {ds.attrs['window']}, {prim}"
    )
    cols = (
        "sample",
        "DLC",
        "Measure",
        "DMD prior",
        "Kalman",
        "Kalman/Measure",
        "paper Measure",
        "paper DMD",
        "paper Kalman",
    )
    for col in cols:
        tab.add_column(col, justify="left" if col in ("sample", "DLC") else "right")
    for s_ in ds["sample"].values:
        s_ = str(s_)
        meas, dmd, kal = (
            float(o.sel(sample=s_, estimator=e)) for e in ("measure", "dmd_prior", prim)
        )
        pr = t3.get(s_, {})
        tab.add_row(
            s_,
            str(ds["dlc"].sel(sample=s_).values),
            f"{meas:.4f}",
            f"{dmd:.4f}",
            f"{kal:.4f}",
            f"{kal / meas:.3f}",
            *(f"{pr[k]:.4f}" if k in pr else "" for k in ("measure", "dmd", "kalman")),
        )
    mean = o.mean("sample")
    meas, dmd, kal = (float(mean.sel(estimator=e)) for e in ("measure", "dmd_prior", prim))
    rows = [t3[s_] for s_ in map(str, ds["sample"].values) if s_ in t3]
    pm = [
        f"{sum(r[k] for r in rows) / len(rows):.4f}" if rows else ""
        for k in ("measure", "dmd", "kalman")
    ]
    tab.add_row(
        "mean",
        "",
        f"{meas:.4f}",
        f"{dmd:.4f}",
        f"{kal:.4f}",
        f"{kal / meas:.3f}",
        *pm,
        style="bold",
    )
    return tab


def analysis_summary(ds) -> str:
    """Headline numbers of a paper analysis (:mod:`workbench.analysis`), one paragraph.

    Parameters
    ----------
    ds : xarray.Dataset
        A stored paper analysis (``result_kind = "paper_analysis"``).

    Returns
    -------
    str
    """
    ds = ds.squeeze(drop=True)  # swept parameters of a multirun job
    f = {k: ds[k].values for k in ("dmd_freq_heave", "fft_peak", "welch_peak")}
    e1 = ds["sv_energy"].sel(dlc=ds["dlc"].values[0]).values
    keep = int(np.searchsorted(e1, 0.95) + 1)
    return (
        f"paper analyses ({', '.join(map(str, ds['dlc'].values))}): heave DMD "
        f"{f['dmd_freq_heave'][0]:.4f} vs FFT {f['fft_peak'][0]:.4f} rad/s (regular), DMD "
        f"{f['dmd_freq_heave'][1]:.4f} vs Welch {f['welch_peak'][1]:.4f} rad/s (stochastic); "
        f"95 % energy keeps {keep} singular values (first {100 * e1[0]:.1f} %)."
    )
