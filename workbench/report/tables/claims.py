"""The claims table: the paper's claims C1-C11, its value beside ours, and whether they agree.

One function per claim judges it from the stored results and analyses and returns its
evidence (ours, agreement, source); :data:`CLAIMS` lists them in order with the rule each is
judged by, and :func:`claims` assembles the table. The claim's wording, where the paper makes
it and the paper's value come from :func:`workbench.reference.paper` (``paper.json``).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from functools import cached_property
from typing import NamedTuple

import numpy as np
import xarray as xr

from workbench.data.schema import DT
from workbench.reference import paper
from workbench.report.document import Table
from workbench.report.inputs import Inputs
from workbench.report.select import (
    LABELS,
    analysis_settings,
    at,
    base,
    common_samples,
    overall,
    primary,
    sample_meta,
    sensitivity,
)
from workbench.report.tables.common import sample_names, scalar

#: What a claim without its input shows.
NEEDS_ANALYSIS = "needs analysis.nc"


@dataclass
class _Evidence:
    """What the claims are judged from: results, analyses, primary filter, base, paper values."""

    res: xr.Dataset
    an: xr.Dataset | None
    prim: str
    b: dict
    v: dict  # the paper's values per claim (paper.json)

    @cached_property
    def ds(self) -> xr.Dataset:
        """The results at the base setting."""
        return at(self.res, self.b)


#: A claim's evidence: [ours, agreement, source], or None where the table has no row for it.
Verdict = list | None


def _c1(ev: _Evidence) -> Verdict:
    """C1: the 95 % singular-value energy keeps 6 modes; the first mode holds 69.8 %."""
    if ev.an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    e = ev.an["sv_energy"].sel(dlc="DLC1").values
    k = int(np.searchsorted(e, 0.95) + 1)
    v = ev.v["C1"]
    ok = k == v["modes"] and abs(100 * e[0] - v["first_mode_pct"]) < 5
    return [f"{k} modes; {100 * e[0]:.1f} %", "yes" if ok else "no", "analysis: sv_energy"]


def _c2(ev: _Evidence) -> Verdict:
    """C2: DLC1's heave dominant frequency, DMD vs FFT, relative error below 0.3 %."""
    an = ev.an
    if an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    d, f = scalar(an["dmd_freq_heave"].sel(dlc="DLC1")), scalar(an["fft_peak"].sel(dlc="DLC1"))
    rel = abs(d - f) / f
    v = ev.v["C2"]
    return [
        f"DMD {d:.4f}, FFT {f:.4f} rad/s ({100 * rel:.3f} %)",
        "yes" if rel < v["rel_err_max"] and abs(d / v["dmd"] - 1) < 0.01 else "no",
        "analysis: dmd_freq_heave, fft_peak",
    ]


def _c3(ev: _Evidence) -> Verdict:
    """C3: DLC2's heave dominant frequency, Welch PSD vs DMD (200-1800 s)."""
    an = ev.an
    if an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    d2, w2 = scalar(an["dmd_freq_heave"].sel(dlc="DLC2")), scalar(an["welch_peak"].sel(dlc="DLC2"))
    dw, dd = abs(w2 / ev.v["C3"]["welch"] - 1), abs(d2 / ev.v["C3"]["dmd"] - 1)
    ok, near = max(dw, dd) <= 0.03, max(dw, dd) <= 0.06
    return [
        f"Welch {w2:.4f}, DMD {d2:.4f} rad/s",
        "yes" if ok else ("partly" if near else "no"),
        "analysis: welch_peak, dmd_freq_heave (200-1800 s)",
    ]


def _c4(ev: _Evidence) -> Verdict:
    """C4: every DMD eigenvalue inside the unit circle."""
    an = ev.an
    if an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    mod = np.sqrt(an["dmd_eig_re"] ** 2 + an["dmd_eig_im"] ** 2)
    mx = float(mod.max())
    moved = scalar(ev.ds["stabilized_eigs"].sum()) if "stabilized_eigs" in ev.res else np.nan
    return [
        f"full-rank DMD max |lambda| = {mx:.5f}; W-DMD eigenvalues pulled inside: {moved:.0f}",
        "yes" if mx < ev.v["C4"]["max_modulus"] else ("partly" if mx < 1.001 else "no"),
        "analysis: dmd_eig_*; results: stabilized_eigs",
    ]


def _c5(ev: _Evidence) -> Verdict:
    """C5: the rank-6 constant (A, B) reproduces DLC1 heave/surge/pitch within 9 %."""
    an = ev.an
    if an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    three = ["PtfmHeave", "PtfmSurge", "PtfmPitch"]
    rv = float(an["rom_rel_err_value"].sel(channel=three).mean())
    rd = float(an["rom_rel_err"].sel(channel=three).mean())
    return [
        f"{_pct(rv)} of the value (the paper's metric); stricter: {_pct(rd)} of the motion "
        "(RMS about the mean)" + ("; the free run diverges" if rv > 10 else ""),
        _c5_agreement(rv, ev.v["C5"]["rel_err_max"]),
        "analysis: rom_rel_err_value, rom_rel_err",
    ]


def _pct(x: float) -> str:
    """A fraction as a percentage with 3 significant digits (1.3e+08 % for a divergence)."""
    return f"{100 * x:.3g} %"


def _c5_agreement(rel_value: float, limit: float) -> str:
    """C5, judged by the paper's own metric: the error relative to the value below the limit.

    The error relative to the motion (RMS about the mean) is printed beside it as the
    stricter reading; it does not decide the verdict.
    """
    return "yes" if rel_value < limit else "no"


def _agree(*parts: bool) -> str:
    """Agreement: "yes" when every part agrees, "partly" when some do, "no" otherwise."""
    return "yes" if all(parts) else ("partly" if any(parts) else "no")


def _c6(ev: _Evidence) -> Verdict:
    """C6: the turning-point peak error, KF vs measurement.

    On the paper's set-up (constant rank-6 (A, B), DLC1 1685-1700 s) from the analysis, else
    from the stored DLC1 series of the results.
    """
    if _has(ev.an, "kf_est"):
        return _c6_analysis(ev.an, ev.v["C6"])
    return _c6_results(ev.res, ev.b, ev.v["C6"])


def turning_point_errors(truth: np.ndarray, meas: np.ndarray, est: np.ndarray):
    """|error| of the measurement and of the estimate at the turning points of the truth.

    Parameters
    ----------
    truth, meas, est : numpy.ndarray
        (T,) one channel.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        Indices of the turning points (local extrema of the truth), and the absolute errors of
        the measurement and of the estimate there.
    """
    from scipy.signal import find_peaks

    idx = np.sort(np.concatenate([find_peaks(truth)[0], find_peaks(-truth)[0]]))
    return idx, np.abs(meas[idx] - truth[idx]), np.abs(est[idx] - truth[idx])


def _c6_analysis(an: xr.Dataset, ref: dict) -> Verdict:
    """C6 on the paper's own set-up: the constant-model KF of the analysis (Fig. 13)."""
    e_m, e_k = [], []
    for c in ("PtfmHeave", "PtfmSurge", "PtfmPitch"):
        t, m, k = (an[v].sel(channel=c).values for v in ("kf_truth", "kf_meas", "kf_est"))
        _, em, ek = turning_point_errors(t, m, k)
        e_m.append(em)
        e_k.append(ek)
    em, ek = np.concatenate(e_m), np.concatenate(e_k)
    red, mx = 1 - ek.mean() / em.mean(), float(ek.max())
    win = "-".join(f"{x:.0f}" for x in (an["t_rom"].values[0], an["t_rom"].values[-1] + DT))
    return [
        f"{100 * red:.1f} %; max {mx:.3f} (DLC1 {win} s, KF on the constant rank-"
        f"{analysis_settings(an)['rank']} (A, B), heave/surge/pitch, normalized units)",
        _agree(100 * red > ref["reduction_pct"] - 10, mx < ref["max_error"]),
        "analysis: kf_truth, kf_meas, kf_est",
    ]


def _c6_results(res: xr.Dataset, b: dict, ref: dict) -> Verdict:
    """C6 from the stored series: the W-DMD KF on the first DLC1 sample with a truth."""
    from scipy.signal import find_peaks

    ds = at(res, b)
    if "estimate" not in ds:
        return ["no series stored", "n.a.", ""]
    dl1 = [s for s in sample_names(ds) if sample_meta(res, s)["dlc"] == "DLC1"]
    for s in dl1:
        tr = ds["truth"].sel(sample=s)
        if not np.isfinite(tr.values).any():
            continue
        chans = ["PtfmHeave", "PtfmSurge", "PtfmPitch"]
        e_m, e_k, mx = [], [], 0.0
        for c in chans:
            t = tr.sel(variable=c).values
            idx = np.concatenate([find_peaks(t)[0], find_peaks(-t)[0]])
            if idx.size == 0:
                continue
            m = ds["estimate"].sel(sample=s, estimator="measure", variable=c).values[idx]
            k = ds["estimate"].sel(sample=s, estimator="kf", variable=c).values[idx]
            e_m.append(np.abs(m - t[idx]))
            e_k.append(np.abs(k - t[idx]))
            mx = max(mx, float(np.abs(k - t[idx]).max()))
        if not e_m:
            continue
        red = 1 - np.concatenate(e_k).mean() / np.concatenate(e_m).mean()
        return [
            f"{100 * red:.1f} %; max {mx:.3f} ({s}, W-DMD KF, normalized units)",
            _agree(100 * red > ref["reduction_pct"] - 10, mx < ref["max_error"]),
            "results: estimate, truth (series)",
        ]
    return ["no DLC1 series stored", "n.a.", ""]


def _c7(ev: _Evidence) -> Verdict:
    """C7: a fixed (A, B) fails under stochastic wind and waves (heave phase lost)."""
    an = ev.an
    if an is None:
        return [NEEDS_ANALYSIS, "n.a.", ""]
    c = an["fixed_corr"].values
    return [
        f"heave correlation {c[0]:.2f} (identification), {c[1]:.2f}, {c[2]:.2f} after "
        f"{an['fixed_span'].values[2].split('-')[0]} s",
        "yes" if c[2] < 0.5 else "no",
        "analysis: fixed_corr",
    ]


def _c8(ev: _Evidence) -> Verdict:
    """C8: the DMD short-term forecast, error below 5 % within 2 s.

    The DMD forecasts of Figs. 12 and 17 (analysis) and the posterior free runs (results).
    """
    post, e2 = _c8_free_runs(ev)
    an = ev.an
    if an is not None:
        h = an["fc_rel_err"].sel(channel="PtfmHeave", fc_horizon=2.0)
        h5 = an["fc_rel_err"].sel(channel="PtfmHeave", fc_horizon=5.0)
        e = {str(d): 100 * scalar(h.sel(dlc=d)) for d in h["dlc"].values}
        e5_ = {str(d): 100 * scalar(h5.sel(dlc=d)) for d in h5["dlc"].values}
        ours = "DMD forecast after 600 steps, heave RMS error / training std (judged on DLC1, "
        ours += "the paper's Fig. 12): " + ", ".join(
            f"{d} {e[d]:.0f} % (2 s), {e5_[d]:.0f} % (5 s)" for d in e
        )
        lim = ev.v["C8"]["err_pct_2s"]
        # the paper's claim is its Fig. 12, DLC1: judged there; the others are context
        agree = ("yes" if e["DLC1"] < lim else "no") if "DLC1" in e else "n.a."
        return [
            ours + (f"; {post}" if post else ""),
            agree,
            "analysis: fc_rel_err" + ("; results: forecast_error" if post else ""),
        ]
    if post:
        agree = "yes" if e2 < ev.v["C8"]["err_pct_2s"] else ("partly" if e2 < 15 else "no")
        return [post, agree, "results"]
    return None


def _c8_free_runs(ev: _Evidence) -> tuple[str, float]:
    """C8's evidence from the results: the posterior free runs' median error at 2 s and 5 s."""
    fe = ev.ds["forecast_error"] if "forecast_error" in ev.ds else None
    if fe is None or "horizon" not in fe.dims:
        return "", float("nan")
    med = fe.median("sample") if "sample" in fe.dims else fe
    e2, e5 = scalar(med.sel(horizon=2.0)), scalar(med.sel(horizon=5.0))
    post = (
        f"free runs of the W-DMD model from the {LABELS.get(ev.prim, ev.prim)} posterior, median "
        f"over samples: {e2:.0f} % at 2 s, {e5:.0f} % at 5 s"
    )
    return post, e2


def _c9(ev: _Evidence) -> Verdict:
    """C9 (rank 6 best, rank 3 worse): over the matrix's samples and over noise seeds.

    Two pieces of evidence, each judged by :func:`_c9_agreement`: the rank points of the
    results (paired over samples, one noise seed each) and the paper analysis's rank study on
    the paper's own window (DLC2 1600-1700 s, paired over noise seeds). The verdict is the
    weaker of the two where both exist.
    """
    res, prim = ev.res, ev.prim
    parts, verdicts, sources = [], [], []
    sens = sensitivity(res, "rank")
    if len(sens) >= 2:
        common = common_samples(res, [s for _, s in sens], prim)
        per = {lab: overall(res, s, prim).sel(sample=common).values for lab, s in sens}
        means = {lab: float(np.mean(x)) for lab, x in per.items()}
        text = ", ".join(f"{k}: {v:.3f}" for k, v in means.items())
        diffs = _paired_differences(per, f"{len(common)} samples (one noise seed each)")
        parts.append(
            f"mean {LABELS.get(prim, prim)} RMSE over {len(common)} samples: {text}; best "
            f"{min(means, key=means.get)}; {diffs}"
        )
        verdicts.append(_c9_agreement(means, per))
        sources.append("results: rmse_overall along the rank points")
    if _has(ev.an, "rw_rmse"):
        text, verdict = _c9_window(ev.an)
        parts.append(text)
        verdicts.append(verdict)
        sources.append("analysis: rw_rmse")
    if not parts:
        return ["needs a rank sweep or the paper analysis", "n.a.", ""]
    order = ["no", "partly", "yes"]
    return ["; ".join(parts), min(verdicts, key=order.index), "; ".join(sources)]


def _c9_window(an: xr.Dataset) -> tuple[str, str]:
    """C9 on the paper's window: RMSE per rank, paired over seeds; measurement -> prior -> KF."""
    prim = str(an.attrs.get("rw_primary", "astkf"))
    rm = an["rw_rmse"]
    per = {f"rank {int(r)}": rm.sel(rw_rank=r, rw_estimator=prim).values for r in rm["rw_rank"]}
    means = {k: float(np.mean(x)) for k, x in per.items()}
    chain = ""
    if 6 in [int(r) for r in rm["rw_rank"]]:
        m = rm.sel(rw_rank=6).mean("rw_seed")
        chain = (
            f"; at rank 6 measurement {float(m.sel(rw_estimator='measure')):.3f} -> DMD prior "
            f"{float(m.sel(rw_estimator='dmd_prior')):.3f} -> {LABELS.get(prim, prim)} "
            f"{float(m.sel(rw_estimator=prim)):.3f}"
        )
    where = (
        f"{an.attrs.get('rw_group', '')} {an.attrs.get('rw_start_s', 0):.0f}-"
        f"{an.attrs.get('rw_end_s', 0):.0f} s"
    )
    n = rm.sizes["rw_seed"]
    text = (
        f"on the paper's window ({where}), mean over {n} noise seeds: "
        + ", ".join(f"{k}: {v:.3f}" for k, v in means.items())
        + f"; {_paired_differences(per, f'{n} noise seeds')}{chain}"
    )
    return text, _c9_agreement(means, per if n >= 2 else None)


def _paired_differences(per: dict[str, np.ndarray], over: str) -> str:
    """Each rank's RMSE minus rank 6's, paired by sample or seed: mean and 95 % t-interval."""
    ref = next((k for k in per if k.endswith(" 6")), None)
    if ref is None:
        return "no rank 6 to compare with"
    parts = []
    for k, x in per.items():
        if k == ref:
            continue
        lo, mid, hi = _t_interval(x - per[ref])
        parts.append(f"{k} - {ref}: {mid:+.3f} [{lo:+.3f}, {hi:+.3f}]")
    return f"paired differences, 95 % t-intervals over the {over}: " + "; ".join(parts)


def _t_interval(d: np.ndarray) -> tuple[float, float, float]:
    """(lo, mean, hi) of the 95 % Student-t interval of the mean of d (NaN below 2 values)."""
    from scipy.stats import t as student

    d = np.asarray(d, float)
    m = float(d.mean()) if d.size else float("nan")
    if d.size < 2:
        return float("nan"), m, float("nan")
    half = float(student.ppf(0.975, d.size - 1) * d.std(ddof=1) / np.sqrt(d.size))
    return m - half, m, m + half


def _c9_agreement(means: dict[str, float], per: dict[str, np.ndarray] | None = None) -> str:
    """C9 verdict: rank 6 best and rank 3 worse beyond its 95 % interval (paired over samples).

    yes: both; partly: rank 6 best only; no: another rank best.
    """
    best = min(means, key=means.get)
    if not best.endswith(" 6"):
        return "no"
    r3 = next((k for k in means if k.endswith(" 3")), None)
    if r3 is None:
        return "partly"
    if per is None:
        return "yes" if means[r3] > 1.1 * means[best] else "partly"
    lo, _, _ = _t_interval(per[r3] - per[best])
    return "yes" if np.isfinite(lo) and lo > 0 else "partly"


def _c10(ev: _Evidence) -> Verdict:
    """C10: over the 32 samples, the minimum Kalman RMSE and the turbulent DMD mean."""
    res, b, v = ev.res, ev.b, ev.v["C10"]
    k = overall(res, b, ev.prim)
    if not k.size:
        return None
    i = int(np.argmin(k.values))
    dmd = overall(res, b, "dmd_prior")
    turb = [s for s in map(str, dmd["sample"].values) if _turbulent(res, s)]
    dm = dmd.sel(sample=turb) if turb else dmd
    spread = f" +/- {float(dm.std()):.3f}" if dm.size > 1 else " (one sample: no spread)"
    whole = k.size >= 32  # the claim is a statement over the whole matrix
    return [
        f"{float(k.min()):.4f} ({str(k['sample'].values[i])}); {float(dm.mean()):.3f}"
        f"{spread} ({len(turb)} turbulent samples; {k.size} samples in all"
        + ("" if whole else f": {k.size} of the 32 samples, not judged")
        + ")",
        _agree(
            abs(float(k.min()) / v["min_kalman"] - 1) < 0.25,
            abs(float(dm.mean()) / v["dmd_turbulent_mean"] - 1) < 0.1,
        )
        if whole
        else "n.a.",
        "results: rmse_overall",
    ]


def _c11(ev: _Evidence) -> Verdict:
    """C11 (TTDspFA the largest error source, 42.9 % of Table 4's squared error): ours, verdict.

    Judged at S6 (Table 4's sample): yes if TTDspFA is the largest share and within 10
    percentage points of the paper's, partly if only the largest, no otherwise. Without S6,
    on the mean over the samples, and at most partly (another sample set).
    """
    ds, prim, ref = ev.ds, ev.prim, ev.v["C11"]
    share = ds["error_share"].sel(estimator=prim)
    share_d = ds["error_share"].sel(estimator="dmd_prior")
    at_s6 = "sample" in share.dims and "S6" in [str(x) for x in share["sample"].values]
    if at_s6:
        k, d, where = share.sel(sample="S6"), share_d.sel(sample="S6"), "at S6 (Table 4's sample)"
    else:
        k = share.mean("sample") if "sample" in share.dims else share
        d = share_d.mean("sample") if "sample" in share_d.dims else share_d
        where = "mean over samples (S6 not in the results)"
    top = str(k.idxmax("variable").item())
    pct = 100 * scalar(k.sel(variable="TTDspFA"))
    is_top = top == ref["variable"]
    close = abs(pct - 100 * ref.get("share_kalman", 0.429)) < 10
    verdict = ("yes" if close else "partly") if is_top else "no"
    if not at_s6 and verdict == "yes":
        verdict = "partly"
    ours = (
        f"largest: {top}; TTDspFA {pct:.1f} % ({LABELS.get(prim, prim)}), "
        f"{100 * scalar(d.sel(variable='TTDspFA')):.1f} % (DMD prior), {where}"
    )
    return [ours, verdict, "results: error_share"]


def _turbulent(res: xr.Dataset, sample: str) -> bool:
    from workbench.data.cases import get_case

    meta = sample_meta(res, sample)
    return meta["is_paper"] and get_case(meta["dlc"]).wind == "turbulent"


def _has(ds: xr.Dataset | None, name: str) -> bool:
    return ds is not None and name in ds.variables


class Claim(NamedTuple):
    """One claim of the paper: its id, the function that judges it, the rule it applies."""

    cid: str
    judge: Callable[[_Evidence], Verdict]
    rule: str


#: The claims in the table's order, each with its rule (printed in the table's note).
CLAIMS = (
    Claim("C1", _c1, "the number of modes equal and the first mode's energy within 5 points"),
    Claim("C2", _c2, "DMD and FFT within 0.3 % and DMD within 1 % of the paper's"),
    Claim("C3", _c3, "both within 3 % (partly within 6 %)"),
    Claim("C4", _c4, "every eigenvalue inside the unit circle (partly within 1.001)"),
    Claim(
        "C5",
        _c5,
        "the error relative to the value below 9 % (the error relative to the motion is shown, "
        "not judged)",
    ),
    Claim(
        "C6",
        _c6,
        "the reduction within 10 points of 73.2 % and the maximum below 0.15 (both: yes; one: "
        "partly)",
    ),
    Claim("C7", _c7, "the heave correlation after 1640 s below 0.5"),
    Claim(
        "C8",
        _c8,
        "DLC1's heave forecast error at 2 s below 5 % (the paper's Fig. 12; other DLCs are "
        "context)",
    ),
    Claim(
        "C9",
        _c9,
        "rank 6 best and rank 3 worse than rank 6 beyond the 95 % t-interval of the paired "
        "differences (partly: rank 6 best only), judged over the matrix's samples and over "
        "noise seeds on the paper's DLC2 1600-1700 s window, the weaker verdict counting",
    ),
    Claim(
        "C10",
        _c10,
        "only over all 32 samples: minimum within 25 % and the turbulent DMD mean within 10 %",
    ),
    Claim(
        "C11",
        _c11,
        "at S6 (Table 4's sample): TTDspFA the largest share and within 10 points of 42.9 % "
        "(partly: largest only, or judged on other samples)",
    ),
)

#: The claims table's note: what the agreement words mean, then every claim's rule.
RULES = (
    "Agreement: yes = same conclusion within the stated tolerance; partly = same direction, "
    "different size or definition; no = a different result; n.a. = input absent or too "
    "few samples to judge. The rules, claim by claim, each judged by the paper's own metric "
    "and case: "
    + "; ".join(f"{c.cid} {c.rule}" for c in CLAIMS)
    + ". C6 is computed from the stored DLC1 series: turning points are the extrema of the "
    "true heave, surge and pitch; the peak error is the mean |error| there."
)


def _row(cid: str, ours: str, agree: str, source: str) -> list:
    """A row of the claims table: the claim's text and the paper's value from paper.json."""
    c = paper()["claims"][cid]
    return [cid, f"{c['claim']} ({c['where']})", c["paper"], ours, agree, source]


def claims(inp: Inputs) -> Table:
    """The claims C1-C11: paper value, our value, agreement (yes / partly / no / n.a.).

    Each claim is judged by its rule in :data:`CLAIMS` (by the paper's own metric and case).

    Parameters
    ----------
    inp : Inputs
        Report inputs (estimation results; the paper analyses for C1-C5, C7).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall", "error_share"), "the claims table")
    values = {cid: c["values"] for cid, c in paper()["claims"].items()}
    ev = _Evidence(res, inp.analysis, primary(res), base(res), values)
    rows = []
    for claim in CLAIMS:
        verdict = claim.judge(ev)
        if verdict is not None:
            rows.append(_row(claim.cid, *verdict))
    return Table(
        "claims",
        "Claims C1-C11 of the paper: paper | ours | agreement",
        ["#", "claim", "paper", "ours", "agrees", "from"],
        rows,
        RULES,
    )
