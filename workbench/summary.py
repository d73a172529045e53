"""Rich tables of results (shared by ``python -m workbench`` and ``python -m workbench.runs``).

Each table puts our numbers beside the paper's (:mod:`workbench.reference`). No table prints a
number that is not a result: a value that is not finite is ``n/a`` (with the reason in
:func:`notes`), a forecast error beyond 1000 % is ``>1000 %``, and :func:`notes` names every
estimate that did no better than the constant segment mean.
"""

from __future__ import annotations

import json

import numpy as np

#: Forecast errors above this (percent) are printed as such, not as a many-digit number.
PCT_CAP = 1000.0


def fmt(value, digits: int = 4) -> str:
    """A number with ``digits`` decimals, or ``n/a`` where it is missing or not finite.

    Parameters
    ----------
    value : float, array scalar or None
        The number.
    digits : int
        Decimals.

    Returns
    -------
    str
    """
    try:
        v = float(value)
    except (TypeError, ValueError):
        return "n/a"
    return f"{v:.{digits}f}" if np.isfinite(v) else "n/a"


def fmt_pct(value) -> str:
    """A percentage: ``12 %``, ``>1000 %`` for a diverged forecast, ``n/a`` if not finite."""
    v = float(value)
    if not np.isfinite(v):
        return "n/a"
    return f">{PCT_CAP:.0f} %" if abs(v) > PCT_CAP else f"{v:.0f} %"


def _ratio(ds, sample: str, estimator: str) -> str:
    return fmt(ds["ratio_to_measure"].sel(sample=sample, estimator=estimator), 3)


def notes(ds) -> list[str]:
    """Warnings and footnotes a table of ``ds`` needs: diverged estimates, n/a explained.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`workbench.estimate.estimate`.

    Returns
    -------
    list of str
        One sentence each, e.g. "warning: in S5 these estimates are no better than the
        constant segment mean (overall RMSE dmd_prior 211, kf 1.9; the mean scores about
        0.98): they do not track the states."
    """
    out: list[str] = []
    if "rmse_overall" not in ds:  # not an estimation result (a paper analysis)
        return out
    by_sample: dict[str, dict[str, dict]] = {}
    for d in json.loads(ds.attrs.get("diverged", "[]") or "[]"):
        by_sample.setdefault(d["sample"], {}).setdefault(d["estimator"], d)  # displacements 1st
    for sample, found in by_sample.items():
        listed = ", ".join(
            f"{e} {_g3(d['rmse'])}{'' if d['group'] == 'displacements' else ' (all 16)'}"
            for e, d in found.items()
        )
        ref = next(iter(found.values()))["reference"]
        out.append(
            f"warning: in {sample} these estimates are no better than the constant segment mean "
            f"(overall RMSE {listed}; the mean scores about {ref:.2f}): they do not track the "
            "states."
        )
    sm = json.loads(ds.attrs.get("sensor_model", "{}") or "{}")
    layout = sm.get("layout") or []
    if layout and len(layout) < 16:
        out.append(
            f"note: only {', '.join(layout)} measured: Measure is n/a for the other channels "
            "and Kalman/Measure is over the measured displacement channels."
        )
    meas = ds["rmse_overall"].sel(estimator="measure")
    if bool((meas == 0).any()):
        out.append("note: noise-free sensors: the measurement is exact, so Kalman/Measure is n/a.")
    return out


def results_table(ds) -> object:
    """The Table-4-like rich table of one sample's result.

    The paper's columns are the same sample's: per variable only for S6 (the paper's
    Table 4), else the Overall (8) row from the sample's Table 3 row; none for a sample of your
    own runs.
    """
    from rich.table import Table

    from workbench.reference import paper

    prim = ds.attrs["primary_filter"]
    sample = str(ds["sample"].values[0])
    ref = _paper_reference(sample)
    r = ds["rmse"].sel(sample=sample)
    tab = Table(
        title=f"{sample} ({str(ds['dlc'].values[0])}): RMSE in normalized units - "
        f"{ds.attrs['protocol']} protocol, rank {ds.attrs['rank']}, "
        f"L = {ds.attrs['window']}, {prim}"
    )
    cols = ["variable", "Measure", "DMD prior", "Kalman", "Kalman/Measure"]
    if ref is not None:
        cols += [f"paper {sample} {k}" for k in ("Measure", "DMD", "Kalman")]
    for col in cols:
        tab.add_column(col, justify="left" if col == "variable" else "right")
    for v in paper()["table4"]["order"]:  # the paper's order of the 8 displacement channels
        meas, dmd, kal = (
            float(r.sel(estimator=mm, variable=v)) for mm in ("measure", "dmd_prior", prim)
        )
        ok = np.isfinite(meas) and meas > 0
        row = [v, fmt(meas), fmt(dmd), fmt(kal), fmt(kal / meas if ok else np.nan, 3)]
        if ref is not None:
            row += _paper_cells(ref["rows"].get(v))
        tab.add_row(*row)
    o = ds["rmse_overall"].sel(sample=sample)
    for group, label in (("displacements", "Overall (8)"), ("all", "Overall (16)")):
        meas, dmd, kal = (
            float(o.sel(estimator=mm, group=group)) for mm in ("measure", "dmd_prior", prim)
        )
        row = [label, fmt(meas), fmt(dmd), fmt(kal)]
        row.append(_ratio(ds, sample, prim) if group == "displacements" else _quot(kal, meas))
        if ref is not None:
            row += _paper_cells(ref["overall"] if group == "displacements" else None)
        tab.add_row(*row, style="bold")
    if ref is not None:
        tab.caption = ref["note"]
    return tab


def _paper_reference(sample: str) -> dict | None:
    """The paper's numbers for this very sample: Table 4 (S6 only) or its Table 3 row."""
    from workbench.reference import paper

    ref = paper()
    if sample == "S6":
        t4 = ref["table4"]["rows"]
        return {"rows": t4, "overall": t4["Overall"], "note": "paper: Table 4 (S6)"}
    row = ref["table3"]["rows"].get(sample)
    if row is None:
        return None
    return {"rows": {}, "overall": row, "note": f"paper: Table 3, row {sample} (overall only)"}


def _paper_cells(pr: dict | None) -> list[str]:
    if pr is None:
        return ["", "", ""]
    return [f"{pr[k]:.4f}" for k in ("measure", "dmd", "kalman")]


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
    group_col = "DLC" if ds.attrs.get("catalogue", "paper") == "paper" else "group"
    cols = (
        "sample",
        group_col,
        "Measure",
        "DMD prior",
        "Kalman",
        "Kalman/Measure",
        "kinematic KF/Measure",
        "paper Measure",
        "paper DMD",
        "paper Kalman",
    )
    kin = "kinematic_kf" in ds["estimator"].values
    for col in cols:
        tab.add_column(col, justify="left" if col in ("sample", group_col) else "right")
    for s_ in ds["sample"].values:
        s_ = str(s_)
        meas, dmd, kal = (
            float(o.sel(sample=s_, estimator=e)) for e in ("measure", "dmd_prior", prim)
        )
        pr = t3.get(s_, {})
        tab.add_row(
            s_,
            str(ds["dlc"].sel(sample=s_).values),
            fmt(meas),
            fmt(dmd),
            fmt(kal),
            _ratio(ds, s_, prim),
            _ratio(ds, s_, "kinematic_kf") if kin else "n/a",
            *(f"{pr[k]:.4f}" if k in pr else "" for k in ("measure", "dmd", "kalman")),
        )
    mean = o.mean("sample", skipna=False)  # a sample without a number makes the mean n/a
    meas, dmd, kal = (float(mean.sel(estimator=e)) for e in ("measure", "dmd_prior", prim))
    rows = [t3[s_] for s_ in map(str, ds["sample"].values) if s_ in t3]
    pm = [
        f"{sum(r[k] for r in rows) / len(rows):.4f}" if rows else ""
        for k in ("measure", "dmd", "kalman")
    ]
    basis = ds["rmse_overall"].sel(group=_basis(ds)).mean("sample", skipna=False)
    tab.add_row(
        "mean",
        "",
        fmt(meas),
        fmt(dmd),
        fmt(kal),
        _quot(float(basis.sel(estimator=prim)), float(basis.sel(estimator="measure"))),
        _quot(float(basis.sel(estimator="kinematic_kf")), float(basis.sel(estimator="measure")))
        if kin
        else "n/a",
        *pm,
        style="bold",
    )
    return tab


def _g3(value) -> str:
    v = float("nan") if value is None else float(value)
    return f"{v:.3g}" if np.isfinite(v) else "not finite"


def _quot(num: float, den: float) -> str:
    ok = np.isfinite(num) and np.isfinite(den) and den > 0
    return fmt(num / den if ok else np.nan, 3)


def _basis(ds) -> str:
    """The group Kalman/Measure is computed over (results before it existed: displacements)."""
    return "measured" if "measured" in ds["group"].values else "displacements"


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
