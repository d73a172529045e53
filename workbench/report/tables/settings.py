"""Beyond the paper: every estimator at the base setting, and one setting varied at a time.

The ablation (every estimator side by side), the filter diagnosis (what each variant's
adaptation did), each estimator's own uncertainty, the sensitivity to one setting, the
identification protocols and the built-in simulator's natural periods. The spectral and
fatigue table is :mod:`workbench.report.spectral`.
"""

from __future__ import annotations

import numpy as np

from workbench.report.document import Table
from workbench.report.inputs import Inputs
from workbench.report.select import (
    LABELS,
    at,
    base,
    common_samples,
    overall,
    points_with,
    primary,
    sensitivity,
    setting,
)
from workbench.report.tables.common import base_label, scalar


def ablation(inp: Inputs) -> Table:
    """Every estimator side by side at the base setting: mean, spread and ratio to Measure.

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall",), "the ablation table")
    b = base(res)
    rows = []
    meas = overall(res, b, "measure")
    for e in map(str, res["estimator"].values):
        o = overall(res, b, e)
        if not o.size:
            continue
        o16 = overall(res, b, e, group="all")
        have = {str(v) for v in meas["sample"].values}
        common = [s for s in map(str, o["sample"].values) if s in have]
        m_ = meas.sel(sample=common)
        ratio = float((o.sel(sample=common) / m_.where(m_ > 0)).mean())  # noise-free: n/a
        rows.append(
            [
                LABELS.get(e, e),
                int(o.size),
                float(o.mean()),
                float(o.std()),
                float(o.min()),
                float(o.max()),
                float(o16.mean()) if o16.size else np.nan,
                ratio,
            ]
        )
    return Table(
        "ablation",
        f"Ablation - every estimator at {base_label(res)} (overall RMSE, normalized)",
        ["estimator", "samples", "mean", "std", "min", "max", "mean, 16 states", "/ Measure"],
        rows,
        "KF, STF (fading factor only), Sage-Husa (noise adaptation only), ASTKF (both) and the "
        "adaptive filter (noise scales by recursive maximum likelihood), where run, share the "
        "same W-DMD models; RTS is the Rauch-Tung-Striebel smoother of the primary filter "
        f"({LABELS.get(primary(res), primary(res))}): its own posteriors, covariances and "
        "models run backwards over the segment (offline: it uses future measurements). The "
        "physics KF is the built-in simulator's linearisation driven by causal inputs (the wave "
        "elevation and wind measured up to each step; a baseline the paper does not have); the "
        "physics oracle, where present, sees the whole record's waves (not causal). The naive "
        "baselines (kinematic KF, random-walk KF, low-pass) know nothing about the turbine.",
    )


def filter_diagnosis(inp: Inputs) -> Table:
    """What each filter variant's adaptation did at the base setting (means over samples).

    Parameters
    ----------
    inp : Inputs
        Report inputs (results with the filter diagnostics).

    Returns
    -------
    Table
    """
    names = ("lambda_mean", "lambda_capped_count", "psd_q_count", "psd_r_count", "nis_mean")
    res = inp.need("results", (*names, "nees_mean"), "the filter diagnosis")
    ds = at(res, base(res))
    rows = []
    for e in ("kf", "stf", "sage_husa", "astkf", "adaptive"):
        if e not in [str(v) for v in ds["estimator"].values]:
            continue
        row = [LABELS.get(e, e), float(ds["ratio_to_measure"].sel(estimator=e).mean())]
        row += [float(ds[n].sel(estimator=e).mean()) for n in (*names, "nees_mean")]
        rows.append(row)
    return Table(
        "filter_diagnosis",
        f"Filter diagnosis - the adaptation at {base_label(res)} (means over samples)",
        [
            "variant",
            "Kalman/Measure",
            "mean lambda",
            "steps at the lambda cap",
            "Q PSD floor fired",
            "R PSD floor fired",
            "NIS/dof",
            "NEES/dof",
        ],
        rows,
        "Counts are over every filtered step of a sample (history and segment). The fading "
        "factor lambda inflates the prior covariance; the PSD floor repairs a Sage-Husa Q (or R) "
        "that went indefinite. A consistent filter has NIS and NEES per degree of freedom near "
        "1; NIS near 1 with NEES far above it is a P too small in a way the innovations cannot "
        "reveal (docs/astkf_diagnosis.md).",
    )


def uncertainty(inp: Inputs) -> Table:
    """Each estimator's own uncertainty at the base setting: +-2 sigma coverage, NIS, NEES.

    Parameters
    ----------
    inp : Inputs
        Report inputs (results with ``coverage_2sigma_overall``).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("coverage_2sigma_overall", "nees_mean"), "the uncertainty table")
    ds = at(res, base(res))
    cov = ds["coverage_2sigma_overall"]
    rows = []
    for e in map(str, ds["estimator"].values):
        c = cov.sel(estimator=e)
        if not np.isfinite(c.sel(group="all")).any():
            continue  # no sigma (priors, smoother, low-pass, physics)
        row = [LABELS.get(e, e)]
        row += [float(c.sel(group=g).mean()) for g in ("displacements", "all")]
        row += [float(ds[v].sel(estimator=e).mean()) for v in ("nis_mean", "nees_mean")]
        rows.append(row)
    lo, hi = res["nees_mean"].attrs.get("chi2_band_95", (np.nan, np.nan))
    return Table(
        "uncertainty",
        f"Uncertainty - each estimator's own sigma at {base_label(res)} (means over samples)",
        ["estimator", "2 sigma coverage, 8 displacements", "16 states", "NIS/dof", "NEES/dof"],
        rows,
        "A consistent estimator covers 0.954 of the true values with +-2 sigma and has NIS and "
        "NEES per degree of freedom near 1 (the 95 % band of a segment mean of independent "
        f"steps is {lo:.3f}-{hi:.3f}; correlated steps widen it). Coverage below 0.954 with "
        "NEES above 1: the filter believes itself more than it should. The measurement's sigma "
        "is the known sensor noise.",
    )


def sensitivity_table(inp: Inputs, name: str) -> Table | None:
    """RMSE vs one setting (rank, window, alpha, threshold) with the spread across samples.

    Parameters
    ----------
    inp : Inputs
        Report inputs.
    name : {"rank", "window", "alpha", "threshold"}
        The setting.

    Returns
    -------
    Table or None
        None when the results do not vary the setting.
    """
    res = inp.need("results", ("rmse_overall",), f"the {name} sensitivity")
    sens = sensitivity(res, name)
    if len(sens) < 2:
        return None
    prim = primary(res)
    common = common_samples(res, [s for _, s in sens], prim)
    rows = []
    for lab, s in sens:
        k = overall(res, s, prim).sel(sample=common).values
        d = overall(res, s, "dmd_prior").sel(sample=common).values
        q1, med, q3 = np.percentile(k, [25, 50, 75])
        rows.append(
            [
                lab,
                s.get("point", "") if isinstance(s, dict) else "",
                float(np.mean(d)),
                float(np.mean(k)),
                float(med),
                f"{q1:.4f}-{q3:.4f}",
                float(k.max()),
            ]
        )
    return Table(
        f"sens_{name}",
        f"Sensitivity to the {name} ({len(common)} samples common to every setting)",
        [
            name,
            "point",
            "DMD prior mean",
            f"{LABELS.get(prim, prim)} mean",
            "median",
            "interquartile",
            "max",
        ],
        rows,
        "Overall RMSE over the 8 displacement channels, normalized units; only settings that "
        "differ from the base in this one setting enter.",
    )


def protocols(inp: Inputs) -> Table | None:
    """Identification protocols side by side: truth, measurement, estimate.

    Clean states (truth), noisy measurements, the filter's own estimates (bootstrap).

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    Table or None
        None without points of more than one protocol.
    """
    res = inp.need("results", ("rmse_overall",), "the protocol comparison")
    b = base(res)
    if not b:
        return None
    prim = primary(res)
    same = {k: setting(res, b, k) for k in ("rank", "window", "model", "refresh", "alpha")}
    sels = []
    for proto in ("truth", "measurement", "estimate"):
        pts = points_with(res, protocol=proto, **same)
        if pts:
            sels.append((proto, {"point": pts[0]}))
    if len(sels) < 2:
        return None
    common = common_samples(res, [s for _, s in sels], prim)
    rows = []
    for proto, s in sels:
        d = overall(res, s, "dmd_prior").sel(sample=common)
        k = overall(res, s, prim).sel(sample=common)
        rows.append(
            [proto, s["point"], float(d.mean()), float(d.max()), float(k.mean()), float(k.max())]
        )
    return Table(
        "protocols",
        f"Identification protocol: what W-DMD is fitted on ({len(common)} common samples)",
        [
            "protocol",
            "point",
            "DMD prior mean",
            "DMD prior max",
            f"{LABELS.get(prim, prim)} mean",
            f"{LABELS.get(prim, prim)} max",
        ],
        rows,
        "truth = the clean simulated states (the paper's apparent protocol; optimistic: a real "
        "digital twin never sees them), measurement = the noisy measurements (default), "
        "estimate = the filter's own posterior estimates (online bootstrap).",
    )


def natural_periods(inp: Inputs) -> Table | None:
    """The built-in simulator's natural periods vs their targets.

    Parameters
    ----------
    inp : Inputs
        Report inputs (the paper analyses).

    Returns
    -------
    Table or None
        None without the analyses or for OpenFAST records.
    """
    an = inp.analysis
    if an is None or "natural_period" not in an or not np.isfinite(an["natural_period"]).any():
        return None
    rows = []
    for d in map(str, an["dof"].values):
        p = scalar(an["natural_period"].sel(dof=d))
        lo, hi = (
            scalar(an["natural_target_lo"].sel(dof=d)),
            scalar(an["natural_target_hi"].sel(dof=d)),
        )
        rows.append(
            [
                d,
                p,
                f"{lo:.2f}-{hi:.2f}",
                "yes" if lo <= p <= hi else "NO",
                scalar(an["natural_damping"].sel(dof=d)),
            ]
        )
    return Table(
        "natural_periods",
        "Built-in simulator: natural periods vs targets",
        ["DOF", "period (s)", "target (s)", "within", "damping ratio"],
        rows,
        "Parked linear system (no wind, rotor stopped); targets from the VolturnUS-S / "
        "IEA-15MW definition report as in iea15_volturnus.md (tower: 0.53 Hz +/- 10 %).",
        digits=3,
    )
