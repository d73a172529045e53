"""Figures beyond the paper, from the estimation results (and the analysis' natural periods).

The estimators side by side at the base point (:func:`ablation`), their consistency over time
(NIS and NEES, :func:`consistency`), the identification protocols (:func:`protocols`), the
forecast skill against the horizon (:func:`forecast_skill`) and the built-in simulator's natural
periods (:func:`natural_periods`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from workbench.report.document import Figure
from workbench.report.figures.common import (
    COLORS,
    Skip,
    at_setting,
    boxes,
    describe,
    estimator_label,
    figure,
    legend_top,
    need_analysis,
    need_results,
    need_vars,
    new_figure,
    save,
    source_note,
    span_text,
)
from workbench.report.inputs import PAPER_COMMAND, Inputs
from workbench.report.select import base, common_samples, overall, points_with, primary, setting


@figure("ablation")
def ablation(inputs: Inputs, out_dir: Path) -> Figure:
    """Mean and standard deviation of the overall RMSE per estimator at the base point."""
    res = need_results(inputs)
    sel = base(res)
    prim = primary(res)
    ests = [str(e) for e in np.atleast_1d(res["estimator"].values)]
    # the variants' own priors are in the ablation table; the figure keeps the primary's
    ests = [e for e in ests if not e.endswith("_prior") or e == "dmd_prior"]
    vals = [overall(res, sel, e).values for e in ests]
    if not any(v.size for v in vals):
        raise Skip(f"no finite overall RMSE at {describe(res, sel)}: run `{PAPER_COMMAND}`.")
    n = max(v.size for v in vals)
    fig, ax = new_figure(1, 1, (max(7.0, 1.0 * len(ests) + 1.5), 4.6))
    a = ax[0, 0]
    x = np.arange(len(ests))
    mean = np.array([np.mean(v) if v.size else np.nan for v in vals])
    std = np.array([np.std(v, ddof=1) if v.size > 1 else 0.0 for v in vals])
    colors = [COLORS.get(e, "tab:gray") for e in ests]
    bars = a.bar(x, mean, yerr=std, capsize=4, color=colors, alpha=0.75, edgecolor="k", lw=0.6)
    for b in np.nonzero([e == prim for e in ests])[0]:
        bars[b].set_linewidth(2.0)
    rng = np.random.default_rng(0)
    for i, v in enumerate(vals):
        a.scatter(
            x[i] + rng.uniform(-0.2, 0.2, v.size), v, s=8, color="k", alpha=0.35, lw=0, zorder=3
        )
    for i, m in enumerate(mean):
        if np.isfinite(m):
            top = max(m + std[i], float(np.max(vals[i])))
            a.annotate(
                f"{m:.3f}",
                (x[i], top),
                xytext=(0, 3),
                textcoords="offset points",
                fontsize=8,
                ha="center",
                va="bottom",
            )
    a.set_xticks(x, [estimator_label(e) for e in ests], rotation=20, ha="right")
    a.set(ylabel="overall RMSE, 8 channels (normalized)", xlabel="estimator")
    a.set_ylim(bottom=0)
    a.grid(axis="y", alpha=0.3)
    a.set_title(f"estimators at the base setting, {n} samples (mean ± std)", fontsize=10)
    cap = (
        f"Overall RMSE (8 displacement channels, normalized units) per estimator, mean ± standard "
        f"deviation over {n} samples (dots: individual samples), at {describe(res, sel)}; "
        f"{estimator_label(prim)} (the primary filter) outlined; the physics KF, a steady-state KF "
        "on the simulator's own linearisation driven causally by the measured waves and wind, is a "
        "reference with model knowledge the data-driven filters lack." + source_note(res)
    )
    return save(fig, out_dir, "ablation", cap)


def _trailing_mean(v: np.ndarray, win: int) -> np.ndarray:
    """Mean of the last ``win`` finite values at each step (fewer at the start)."""
    ok = np.isfinite(v)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.maximum(np.arange(1, v.size + 1) - win, 0)
    cnt = n[1:] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[1:] - c[lo]) / cnt, np.nan)


@figure("consistency")
def consistency(inputs: Inputs, out_dir: Path) -> Figure:
    """NIS and NEES per degree of freedom over time for each filter variant (one sample).

    From the results' ``nis`` and ``nees`` series at the base point (S5 if kept).
    """
    from workbench.estimate.diagnostics import chi2_band

    res = need_results(inputs)
    need_vars(res, "nis", "nees", "time")
    ds = at_setting(res, base(res))
    kept = [str(s) for s in np.atleast_1d(ds["sample"].values)]
    kept = (
        [s for s in kept if np.isfinite(ds["nees"].sel(sample=s)).any()]
        if "sample" in ds.dims
        else kept
    )
    if not kept:
        raise Skip(
            f"no sample has NEES series at {describe(res, base(res))}: run `{PAPER_COMMAND}`."
        )
    sample = "S5" if "S5" in kept else kept[0]
    one = ds.sel(sample=sample) if "sample" in ds.dims else ds
    known = ("kf", "stf", "sage_husa", "astkf", "adaptive")
    variants = [e for e in known if e in one["estimator"].values]
    t = one["time"].values
    win = 40  # 1 s at 40 Hz
    fig, ax = new_figure(2, 1, (9, 6.2), sharex=True)
    q = int(np.isfinite(one["estimate"].sel(estimator="measure")).any("step").sum())
    for a, name, dof in ((ax[0, 0], "nis", q), (ax[1, 0], "nees", 16)):
        for e in variants:
            v = one[name].sel(estimator=e).values.astype(float)
            m = _trailing_mean(v, win)
            a.plot(t, m, lw=1.0, color=COLORS.get(e), label=estimator_label(e))
        lo, hi = chi2_band(win * dof)
        a.axhspan(lo, hi, color="0.85", zorder=0, label="95 % band, consistent filter")
        a.set_yscale("log")
        from matplotlib.ticker import LogLocator, ScalarFormatter

        a.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a.yaxis.set_major_formatter(ScalarFormatter())  # 0.5, 1, 2, 5, ... readable on a log axis
        a.set_ylabel(f"{name.upper()} per dof, 1 s mean")
        a.grid(alpha=0.3, which="both")
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    legend_top(fig, ax[0, 0])
    cap = (
        f"Consistency over time, {sample} at {describe(res, base(res))}: trailing 1 s means of "
        "the normalised innovation squared (top, per measured row) and of the normalised "
        "estimation error squared (bottom, per state; the truth is used for scoring only) of "
        "each filter variant; grey: the 95 % band of a 1 s mean for a consistent filter "
        "(independent steps). NIS near 1 with NEES far above 1 is a filter whose P is too "
        "small in a way its innovations do not reveal (docs/astkf_diagnosis.md)." + source_note(res)
    )
    return save(fig, out_dir, "consistency", cap)


_PROTOCOL_KEYS = (
    "model",
    "rank",
    "window",
    "alpha",
    "refresh",
    "threshold_k",
    "method",
    "primary",
    "noise",
    "data",
)


def _clip_outliers(a, groups: list[list[np.ndarray]], factor: float = 10.0) -> str:
    """Cap a log axis at ``factor`` x the largest median; mark what lies above (caption note).

    The truth protocol's DMD prior can be off by orders of magnitude on a few samples (the
    clean-state identification at L = 100 is ill-posed there); drawn to scale, those squash
    every other box to a line.
    """
    vals = [np.asarray(x, float) for g in groups for x in g]
    meds = [float(np.nanmedian(x)) for x in vals if np.isfinite(x).any()]
    if not meds:
        return ""
    top = factor * max(meds)
    above = [(i, j, x[x > top]) for i, g in enumerate(groups) for j, x in enumerate(g)]
    above = [(i, j, v) for i, j, v in above if v.size]
    if not above:
        return ""
    a.set_ylim(top=top)
    n = len(groups[0])
    for i, j, v in above:
        xpos = i + (j - (n - 1) / 2) * 0.75 / n  # as boxes places series j
        a.plot([xpos], [top], marker="^", color="k", ms=6, clip_on=False, zorder=5)
        a.annotate(
            f"{v.size} above, max {v.max():.3g}",
            (xpos, top),
            xytext=(4, -10),
            textcoords="offset points",
            fontsize=7,
        )
    total = sum(v.size for _, _, v in above)
    return (
        f" The axis stops at {top:.3g} ({factor:g} x the largest median); {total} value(s) "
        f"above it are marked with a triangle and their maximum."
    )


@figure("protocols")
def protocols(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE of the DMD prior and the primary filter under the three protocols."""
    res = need_results(inputs)
    b = base(res)
    why = (
        f"needs the truth/measurement/estimate protocol points of the paper sweep: run "
        f"`{PAPER_COMMAND}`."
    )
    if "point" not in res.dims or "run_protocol" not in res:
        raise Skip(why)
    ref = {k: setting(res, b, k) for k in _PROTOCOL_KEYS if f"run_{k}" in res}
    found = []
    for proto in ("truth", "measurement", "estimate"):
        pts = points_with(res, protocol=proto, **ref)
        if pts:
            p = b["point"] if b.get("point") in pts else pts[0]
            found.append((proto, {"point": p}))
    if len(found) < 2:
        raise Skip(why)
    prim = primary(res)
    ests = [e for e in ("dmd_prior", prim) if e in res["estimator"].values]
    keep = common_samples(res, [s for _, s in found], prim)
    if not keep:
        raise Skip(why)
    groups = [[overall(res, s, e).sel(sample=keep).values for e in ests] for _, s in found]
    fig, ax = new_figure(1, 1, (7, 4.6))
    a = ax[0, 0]
    boxes(a, groups, [estimator_label(e) for e in ests], [COLORS.get(e, "tab:gray") for e in ests])
    a.set_xticks(range(len(found)), [f"{p}\n(point {s['point']})" for p, s in found])
    a.set(
        xlabel="data the windowed model is identified on",
        ylabel="overall RMSE, 8 displacement channels\n(normalized, -, log scale)",
    )
    a.set_yscale("log")
    a.grid(axis="y", alpha=0.3)
    a.set_title(f"protocols over {len(keep)} common samples", fontsize=10)
    clip = _clip_outliers(a, groups)
    cap = (
        f"Overall RMSE (8 displacement channels, normalized units) of the DMD prior and "
        f"{estimator_label(prim)} when the windowed model is identified on the clean truth, the "
        f"noisy measurement or the filter's own estimate, over the {len(keep)} common samples "
        f"({span_text(keep)}; log scale); other settings as {describe(res, b)}.{clip}"
        + source_note(res)
    )
    return save(fig, out_dir, "protocols", cap)


@figure("forecast_skill")
def forecast_skill(inputs: Inputs, out_dir: Path) -> Figure:
    """Relative forecast error against the horizon at the base point, DLC1 vs the others."""
    res = need_results(inputs)
    need_vars(res, "forecast_error")
    sel = base(res)
    ds = at_setting(res, sel)
    fe = ds["forecast_error"]
    if "sample" not in fe.dims:
        fe = fe.expand_dims(sample=[str(ds["sample"].values)])
    fe = fe.transpose("sample", "horizon")
    ok = np.isfinite(fe.values).any(axis=1)
    fe = fe.isel(sample=np.nonzero(ok)[0])
    if fe.sizes["sample"] == 0:
        raise Skip(f"no forecast errors at {describe(res, sel)}: run `{PAPER_COMMAND}`.")
    h = fe["horizon"].values
    if "dlc" in fe.coords:
        dlc = np.asarray(fe["dlc"].values).astype(str)
        first = "DLC1"
        parts = [
            (f"{first} (regular wave, steady wind)", dlc == first),
            ("stochastic DLCs", dlc != first),
        ]
    else:
        parts = [("all samples", np.ones(fe.sizes["sample"], bool))]
    fig, ax = new_figure(1, 1, (7, 4.4))
    a = ax[0, 0]
    for (lab, m), c in zip(parts, ("tab:blue", "tab:red", "tab:green"), strict=False):
        if not m.any():
            continue
        v = fe.values[m]
        q1, med, q3 = np.nanpercentile(v, [25, 50, 75], axis=0)
        a.fill_between(h, q1, q3, color=c, alpha=0.2)
        names = [str(x) for x in np.atleast_1d(fe["sample"].values)[m]]
        what = (
            f"sample {names[0]}"
            if len(names) == 1
            else f"median, quartiles of {len(names)} samples"
        )
        a.plot(h, med, "o-", color=c, label=f"{lab}: {what}")
    a.set(xlabel="forecast horizon (s)", ylabel="relative forecast error (%)")
    a.set_ylim(bottom=0)
    a.set_xticks(h)
    a.grid(alpha=0.3)
    a.legend(fontsize=8, loc="lower right")
    long = str(res["forecast_error"].attrs.get("long_name", "relative forecast error"))
    cap = (
        f"Forecast skill: {long} (percent), against the horizon, at {describe(res, sel)}; line: "
        "median over samples, band: interquartile range." + source_note(res)
    )
    return save(fig, out_dir, "forecast_skill", cap)


@figure("natural_periods")
def natural_periods(inputs: Inputs, out_dir: Path) -> Figure:
    """Natural periods of the built-in simulator against the target ranges per DOF."""
    ds = need_analysis(inputs, "natural_period", "natural_target_lo", "natural_target_hi")
    per = ds["natural_period"].values
    if not np.isfinite(per).any():
        raise Skip(
            "natural periods exist only for the built-in simulator (the analysis is of OpenFAST "
            "records): run `python -m workbench +point=figures data=builtin` for them."
        )
    dofs = [str(d) for d in ds["dof"].values]
    lo, hi = ds["natural_target_lo"].values, ds["natural_target_hi"].values
    y = np.arange(len(dofs))[::-1]
    fig, ax = new_figure(1, 1, (7.5, 4.2))
    a = ax[0, 0]
    a.barh(y, hi - lo, left=lo, height=0.5, color="tab:green", alpha=0.3, label="target range")
    inside = (per >= lo) & (per <= hi)
    a.scatter(per[inside], y[inside], color="tab:blue", zorder=3, label="simulator (in range)")
    if (~inside & np.isfinite(per)).any():
        m = ~inside & np.isfinite(per)
        a.scatter(
            per[m], y[m], color="tab:red", marker="x", s=50, zorder=3, label="simulator (outside)"
        )
    for yi, p in zip(y, per, strict=True):
        if np.isfinite(p):
            a.annotate(f"{p:.1f} s", (p, yi), xytext=(6, 6), textcoords="offset points", fontsize=7)
    a.set_xscale("log")
    span = np.concatenate([lo, hi, per[np.isfinite(per)]])
    a.set_xlim(span.min() / 1.3, span.max() * 1.6)  # room for the labels right of the points
    a.set_yticks(y, dofs)
    a.set(xlabel="natural period (s, log scale)", ylabel="degree of freedom")
    a.grid(axis="x", which="both", alpha=0.3)
    a.legend(fontsize=8, loc="lower right", framealpha=0.9)
    cap = (
        "Natural periods of the built-in simulator's parked linear system per degree of freedom "
        "(points) against the target ranges it was tuned to (bars)." + source_note(ds)
    )
    return save(fig, out_dir, "natural_periods", cap)
