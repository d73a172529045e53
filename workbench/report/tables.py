"""The report's tables: the paper's Tables 1-4 and claims C1-C11 beside ours, and more.

Beyond the paper: ablation, sensitivities, protocols, natural periods, study, provenance.

Every function takes the stored datasets (:class:`~workbench.report.inputs.Inputs`) and returns
a :class:`~workbench.report.document.Table`; nothing is simulated or estimated. A needed
variable that is absent raises :class:`~workbench.errors.DataError` naming it (the CLI's one
sentence and exit code 2). The paper's numbers come from :func:`workbench.reference.paper`.
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from workbench.data.schema import DT, units
from workbench.reference import paper
from workbench.report.document import Table
from workbench.report.inputs import PAPER_COMMAND, Inputs
from workbench.report.select import (
    LABELS,
    analysis_settings,
    at,
    base,
    common_samples,
    overall,
    points_with,
    primary,
    sample_meta,
    sensitivity,
    setting,
)

PRETTY = {
    "PtfmSurge": "Surge",
    "PtfmSway": "Sway",
    "PtfmHeave": "Heave",
    "PtfmRoll": "Roll",
    "PtfmPitch": "Pitch",
    "PtfmYaw": "Yaw",
    "TTDspFA": "TTDspFA",
    "RotSpeed": "RotSpeed",
}


def _f(x: object) -> float:
    try:
        v = float(np.asarray(x).squeeze())
    except (TypeError, ValueError):
        return float("nan")
    return v


def _base_label(results: xr.Dataset) -> str:
    from workbench.report.select import describe_base

    b = base(results)
    return describe_base(b) if b else "the results"


def _samples(results: xr.Dataset) -> list[str]:
    return [str(s) for s in np.atleast_1d(results["sample"].values)]


# ---------------------------------------------------------------------------- paper tables
def table1(inp: Inputs) -> Table:
    """Table 1: the load-case matrix, the paper's window statistics of the inputs beside ours.

    Parameters
    ----------
    inp : Inputs
        Report inputs (estimation results needed; ``input_mean``/``input_std`` optional).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall",), "Table 1")
    ds = at(res, base(res))
    has = "input_mean" in ds
    rows = []
    for s in _samples(ds):
        smp = sample_meta(res, s)
        p = smp["paper"]
        ours = [float("nan")] * 4
        if has:
            m = ds["input_mean"].sel(sample=s)
            sd = ds["input_std"].sel(sample=s)
            ours = [
                _f(m.sel(input="Wind1VelX")),
                _f(sd.sel(input="Wind1VelX")),
                _f(m.sel(input="Wave1Elev")),
                _f(sd.sel(input="Wave1Elev")),
            ]
        case = get_case_row(smp["dlc"]) if smp["is_paper"] else "your own run"
        rows.append(
            [
                s,
                smp["dlc"],
                case,
                smp["segment"],
                f"{smp['t_start']:.0f}-{smp['t_end']:.0f}",
                p.get("paper_vel_mean"),
                ours[0],
                p.get("paper_vel_std"),
                ours[1],
                p.get("paper_ele_mean"),
                ours[2],
                p.get("paper_ele_std"),
                ours[3],
            ]
        )
    notes = (
        "Wind speed (m/s) and wave elevation (m) over each 40 s analysis segment; the paper's "
        "values where it prints them (blank otherwise)."
    )
    if not has:
        notes += " Our input statistics are absent from these results (older version)."
    return Table(
        "table1",
        "Table 1 - load-case matrix: input statistics per sample, paper | ours",
        [
            "sample",
            "DLC",
            "case",
            "segment",
            "window (s)",
            "U mean paper",
            "U mean ours",
            "U std paper",
            "U std ours",
            "eta mean paper",
            "eta mean ours",
            "eta std paper",
            "eta std ours",
        ],
        rows,
        notes,
        digits=3,
    )


def get_case_row(dlc: str) -> str:
    """A load case in a few words (wave Hs/Tp, wind), for Table 1.

    Parameters
    ----------
    dlc : str
        ``DLC1`` .. ``DLC8``.

    Returns
    -------
    str
    """
    from workbench.data.cases import get_case

    c = get_case(dlc)
    wave = "still water" if c.wave == "still" else f"{c.wave} Hs {c.hs:g} m Tp {c.tp:g} s"
    if getattr(c, "ramp", None):  # DLC5 falls 14.6 -> 5.8 m/s, DLC6 rises 5.3 -> 9.7 m/s
        return f"{wave}, ramp wind {c.ramp[0]:.1f} -> {c.ramp[1]:.1f} m/s over the record"
    return f"{wave}, {c.wind} wind {c.wind_mean:g} m/s"


def table2(inp: Inputs) -> list[Table]:
    """Table 2: response statistics of DLC1 and DLC2, paper | ours.

    The paper's are over 0-1800 s; ours over 0-1800 s and 200-1800 s.

    Parameters
    ----------
    inp : Inputs
        Report inputs (the paper analyses needed).

    Returns
    -------
    list of Table
        One per DLC.
    """
    an = inp.need("analysis", ("stat_mean", "stat_std"), "Table 2")
    ref = paper()["table2"]
    out = []
    for dlc in ("DLC1", "DLC2"):
        if dlc not in an["dlc"].values:
            continue
        rows = []
        for j, ch in enumerate(ref["channels"]):
            m = an["stat_mean"].sel(dlc=dlc, channel=ch)
            s = an["stat_std"].sel(dlc=dlc, channel=ch)
            rows.append(
                [
                    PRETTY[ch],
                    units(ch),
                    ref[dlc]["mean"][j],
                    _f(m.isel(span=0)),
                    _f(m.isel(span=1)),
                    ref[dlc]["std"][j],
                    _f(s.isel(span=0)),
                    _f(s.isel(span=1)),
                ]
            )
        out.append(
            Table(
                f"table2_{dlc.lower()}",
                f"Table 2 - {dlc} response statistics, paper | ours",
                [
                    "channel",
                    "unit",
                    "mean paper",
                    "mean ours 0-1800 s",
                    "mean ours 200-1800 s",
                    "std paper",
                    "std ours 0-1800 s",
                    "std ours 200-1800 s",
                ],
                rows,
                "The paper's statistics include the start-up transient (0-1800 s); ours are "
                "given over the same span and after the 200 s start-up. The paper prints heave "
                "as positive mean (sign convention) and labels rotor speed m/s (it is rpm).",
            )
        )
    return out


def table3(inp: Inputs) -> Table:
    """Table 3: overall RMSE per sample (rank 6), paper | ours, with Kalman/Measure.

    Parameters
    ----------
    inp : Inputs
        Report inputs (estimation results).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall",), "Table 3")
    b = base(res)
    prim = primary(res)
    ref = paper()["table3"]["rows"]
    rows, acc = [], []
    has_kin = "kinematic_kf" in [str(e) for e in res["estimator"].values]
    kin_all = overall(res, b, "kinematic_kf") if has_kin else None
    same = _same_protocol(res, b, prim)  # ours under the paper's (truth) protocol, if run
    for s in _samples(res):
        o = {e: overall(res, b, e) for e in ("measure", "dmd_prior", prim)}
        vals = [_pick(o[e], s) for e in ("measure", "dmd_prior", prim)]
        all16 = _pick(overall(res, b, prim, group="all"), s)
        kin = _pick(kin_all, s) if has_kin else np.nan
        if all(np.isnan(v) for v in vals):
            continue
        r = ref.get(s, {})
        pr = r.get("kalman", np.nan) / r["measure"] if r else np.nan
        rows.append(
            [
                s,
                sample_meta(res, s)["dlc"],
                r.get("measure"),
                vals[0],
                r.get("dmd"),
                vals[1],
                r.get("kalman"),
                vals[2],
                pr,
                vals[2] / vals[0] if vals[0] else np.nan,
                all16,
                kin,
                kin / vals[0] if vals[0] else np.nan,
                *([_pick(same[e], s) for e in same] if same else []),
            ]
        )
        acc.append([r.get("measure", np.nan), vals[0], r.get("dmd", np.nan), vals[1]])
        acc[-1] += [r.get("kalman", np.nan), vals[2], pr, rows[-1][9], all16, kin, rows[-1][12]]
        acc[-1] += rows[-1][13:]
    if rows:
        mean = np.nanmean(np.array(acc, float), axis=0)
        rows.append(["mean", "", *mean.tolist()])
    return Table(
        "table3",
        f"Table 3 - overall RMSE per sample ({_base_label(res)}), paper | ours",
        [
            "sample",
            "DLC",
            "Measure paper",
            "Measure ours",
            "DMD paper",
            "DMD prior ours",
            "Kalman paper",
            f"{LABELS.get(prim, prim)} ours",
            "Kalman/Measure paper",
            "Kalman/Measure ours",
            f"{LABELS.get(prim, prim)} ours, 16 states",
            "kinematic KF ours",
            "kinematic KF/Measure ours",
            *(f"{LABELS.get(e, e)}/Measure ours, truth protocol" for e in same),
        ],
        rows,
        ("" if not same else _SAME_NOTE)
        + "Normalized units (each channel z-scored by its noisy segment measurement). Overall = "
        "RMS over the 8 displacement channels (Table 4's Overall row equals it); the "
        "'16 states' column is over all 16 states. The ratio Kalman/Measure is the comparable "
        "figure across set-ups. The kinematic KF knows nothing about the turbine: a "
        "constant-velocity KF per degree of freedom on the measured displacement and rate "
        "(workbench.baselines.naive), the baseline a data-driven model has to beat.",
    )


def _pick(da: xr.DataArray, s: str) -> float:
    vals = [str(v) for v in np.atleast_1d(da["sample"].values)]
    return _f(da.sel(sample=s)) if s in vals else float("nan")


def table4(inp: Inputs, sample: str = "S6") -> Table:
    """Table 4: RMSE per state variable of one sample (S6), paper | ours.

    Parameters
    ----------
    inp : Inputs
        Report inputs (estimation results with ``rmse``).
    sample : str
        The sample (the paper's S6).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse", "rmse_overall"), "Table 4")
    ds = at(res, base(res))
    prim = primary(res)
    ref = paper()["table4"]
    if sample not in _samples(ds):  # the paper's numbers are S6's: no other sample beside them
        from workbench.report.inputs import MissingInput

        raise MissingInput(
            f"Table 4 is the paper's sample {sample}, which these results do not hold "
            f"(they hold {', '.join(_samples(ds)[:6])}); run a sweep over {sample} (e.g. "
            f"`{PAPER_COMMAND}`)"
        )
    rows = []
    for v in ref["order"]:
        r = ref["rows"][v]
        ours = [_f(ds["rmse"].sel(sample=sample, estimator=e, variable=v)) for e in _cols(prim)]
        rows.append([PRETTY[v], r["measure"], ours[0], r["dmd"], ours[1], r["kalman"], ours[2]])
    r = ref["rows"]["Overall"]
    ours = [
        _f(ds["rmse_overall"].sel(sample=sample, estimator=e, group="displacements"))
        for e in _cols(prim)
    ]
    rows.append(["Overall", r["measure"], ours[0], r["dmd"], ours[1], r["kalman"], ours[2]])
    return Table(
        "table4",
        f"Table 4 - sample {sample}, RMSE per state variable ({_base_label(res)}), paper | ours",
        [
            "variable",
            "Measure paper",
            "Measure ours",
            "DMD paper",
            "DMD prior ours",
            "Kalman paper",
            f"{LABELS.get(prim, prim)} ours",
        ],
        rows,
        "Normalized units. Overall = RMS of the 8 rows.",
    )


_SAME_NOTE = (
    "Like for like: the paper's numbers come from models identified on the clean states (its "
    "apparent protocol); the last columns are ours under that same truth protocol, the base "
    "columns under the protocol of the base point. "
)


def _same_protocol(res: xr.Dataset, b: dict, prim: str) -> dict:
    """Kalman/Measure per sample under the truth protocol at the base's other settings.

    Returns ``{estimator: DataArray}`` for the primary and the plain KF, {} when the results
    hold no truth-protocol point (or the base is one).
    """
    if not b or setting(res, b, "protocol") == "truth":
        return {}
    keep = {k: setting(res, b, k) for k in ("rank", "window", "model") if f"run_{k}" in res}
    pts = points_with(res, protocol="truth", **keep)
    if not pts:
        return {}
    sel = {"point": pts[0]}
    meas = overall(res, sel, "measure")
    ests = [prim] + (["kf"] if prim != "kf" else [])
    have = [str(e) for e in res["estimator"].values]
    return {e: overall(res, sel, e) / meas for e in ests if e in have}


def _cols(prim: str) -> tuple[str, str, str]:
    return ("measure", "dmd_prior", prim)


# ---------------------------------------------------------------------------- claims
def claims(inp: Inputs) -> Table:
    """The claims C1-C11: paper value, our value, agreement (yes / partly / no / n.a.).

    Parameters
    ----------
    inp : Inputs
        Report inputs (estimation results; the paper analyses for C1-C5, C7).

    Returns
    -------
    Table
    """
    res = inp.need("results", ("rmse_overall", "error_share"), "the claims table")
    an = inp.analysis
    prim = primary(res)
    b = base(res)
    rows: list[list] = []

    ref = paper()["claims"]
    v = {cid: c["values"] for cid, c in ref.items()}

    def row(cid, _claim, _paper, ours, agree, source):  # claim and paper text from paper.json
        c = ref[cid]
        rows.append([cid, f"{c['claim']} ({c['where']})", c["paper"], ours, agree, source])

    na = "needs analysis.nc"
    # C1
    if an is not None:
        e = an["sv_energy"].sel(dlc="DLC1").values
        k = int(np.searchsorted(e, 0.95) + 1)
        row(
            "C1",
            "95 % singular-value energy keeps 6 modes; first mode 69.8 % (DLC1 1685-1700 s)",
            "6 modes; 69.8 %",
            f"{k} modes; {100 * e[0]:.1f} %",
            "yes"
            if k == v["C1"]["modes"] and abs(100 * e[0] - v["C1"]["first_mode_pct"]) < 5
            else "no",
            "analysis: sv_energy",
        )
    else:
        row("C1", "95 % energy keeps 6 modes", "6; 69.8 %", na, "n.a.", "")
    # C2, C3
    if an is not None:
        d, f = _f(an["dmd_freq_heave"].sel(dlc="DLC1")), _f(an["fft_peak"].sel(dlc="DLC1"))
        rel = abs(d - f) / f
        row(
            "C2",
            "DLC1 heave dominant frequency: DMD vs FFT, relative error < 0.3 %",
            "DMD 0.628, FFT 0.63 rad/s",
            f"DMD {d:.4f}, FFT {f:.4f} rad/s ({100 * rel:.3f} %)",
            "yes" if rel < v["C2"]["rel_err_max"] and abs(d / v["C2"]["dmd"] - 1) < 0.01 else "no",
            "analysis: dmd_freq_heave, fft_peak",
        )
        d2, w2 = _f(an["dmd_freq_heave"].sel(dlc="DLC2")), _f(an["welch_peak"].sel(dlc="DLC2"))
        dw, dd = abs(w2 / v["C3"]["welch"] - 1), abs(d2 / v["C3"]["dmd"] - 1)
        ok, near = max(dw, dd) <= 0.03, max(dw, dd) <= 0.06
        row(
            "C3",
            "DLC2 heave dominant frequency: Welch PSD vs DMD",
            "Welch 0.5984, DMD 0.6017 rad/s",
            f"Welch {w2:.4f}, DMD {d2:.4f} rad/s",
            "yes" if ok else ("partly" if near else "no"),
            "analysis: welch_peak, dmd_freq_heave (200-1800 s)",
        )
        mod = np.sqrt(an["dmd_eig_re"] ** 2 + an["dmd_eig_im"] ** 2)
        mx = float(mod.max())
        moved = _f(at(res, b)["stabilized_eigs"].sum()) if "stabilized_eigs" in res else np.nan
        row(
            "C4",
            "all DMD eigenvalues inside the unit circle",
            "all |lambda| < 1",
            f"full-rank DMD max |lambda| = {mx:.5f}; W-DMD eigenvalues pulled inside: {moved:.0f}",
            "yes" if mx < v["C4"]["max_modulus"] else ("partly" if mx < 1.001 else "no"),
            "analysis: dmd_eig_*; results: stabilized_eigs",
        )
        three = ["PtfmHeave", "PtfmSurge", "PtfmPitch"]
        rv = float(an["rom_rel_err_value"].sel(channel=three).mean())
        rd = float(an["rom_rel_err"].sel(channel=three).mean())
        row(
            "C5",
            "rank-6 constant (A, B) reproduces DLC1 heave/surge/pitch 1685-1700 s, mean "
            "relative error < 9 %",
            "< 9 %",
            f"{_pct(rv)} of the value (the paper's metric); stricter: {_pct(rd)} of the motion "
            "(RMS about the mean)" + ("; the free run diverges" if rv > 10 else ""),
            _c5_agreement(rv, v["C5"]["rel_err_max"]),
            "analysis: rom_rel_err_value, rom_rel_err",
        )
    else:
        for cid in ("C2", "C3", "C4", "C5"):
            row(cid, "(frequency / ROM analyses)", "", na, "n.a.", "")
    # C6: turning-point peak error, KF vs measurement: the paper's set-up (constant rank-6
    # (A, B), DLC1 1685-1700 s, analysis), else the stored DLC1 series of the results
    row(*(_claim_c6_analysis(an, v["C6"]) if _has(an, "kf_est") else _claim_c6(res, b, v["C6"])))
    # C7
    if an is not None:
        c = an["fixed_corr"].values
        row(
            "C7",
            "fixed (A, B) fails under stochastic wind/waves (heave phase lost after 1640 s)",
            "fails (phase reversal)",
            f"heave correlation {c[0]:.2f} (identification), {c[1]:.2f}, {c[2]:.2f} after "
            f"{an['fixed_span'].values[2].split('-')[0]} s",
            "yes" if c[2] < 0.5 else "no",
            "analysis: fixed_corr",
        )
    else:
        row("C7", "fixed (A, B) fails", "fails", na, "n.a.", "")
    # C8: the DMD forecasts of Figs. 12 and 17 (analysis) and the posterior free runs (results)
    ds = at(res, b)
    fe = ds["forecast_error"] if "forecast_error" in ds else None
    post = ""
    if fe is not None and "horizon" in fe.dims:
        med = fe.median("sample") if "sample" in fe.dims else fe
        e2, e5 = _f(med.sel(horizon=2.0)), _f(med.sel(horizon=5.0))
        post = (
            f"free runs of the W-DMD model from the {LABELS.get(prim, prim)} posterior, median "
            f"over samples: {e2:.0f} % at 2 s, {e5:.0f} % at 5 s"
        )
    if an is not None:
        h = an["fc_rel_err"].sel(channel="PtfmHeave", fc_horizon=2.0)
        h5 = an["fc_rel_err"].sel(channel="PtfmHeave", fc_horizon=5.0)
        e = {str(d): 100 * _f(h.sel(dlc=d)) for d in h["dlc"].values}
        e5_ = {str(d): 100 * _f(h5.sel(dlc=d)) for d in h5["dlc"].values}
        ours = "DMD forecast after 600 steps, heave RMS error / training std (judged on DLC1, "
        ours += "the paper's Fig. 12): " + ", ".join(
            f"{d} {e[d]:.0f} % (2 s), {e5_[d]:.0f} % (5 s)" for d in e
        )
        lim = v["C8"]["err_pct_2s"]
        # the paper's claim is its Fig. 12, DLC1: judged there; the others are context
        agree = ("yes" if e["DLC1"] < lim else "no") if "DLC1" in e else "n.a."
        row(
            "C8",
            "DMD short-term forecast accurate to ~5 s; error < 5 % within 2 s",
            "< 5 % at 2 s",
            ours + (f"; {post}" if post else ""),
            agree,
            "analysis: fc_rel_err" + ("; results: forecast_error" if post else ""),
        )
    elif post:
        agree = "yes" if e2 < v["C8"]["err_pct_2s"] else ("partly" if e2 < 15 else "no")
        row("C8", "DMD forecast error < 5 % within 2 s", "< 5 % at 2 s", post, agree, "results")
    row("C9", None, None, *_claim_c9(res, an, prim))
    # C10
    k = overall(res, b, prim)
    if k.size:
        i = int(np.argmin(k.values))
        dmd = overall(res, b, "dmd_prior")
        turb = [s for s in map(str, dmd["sample"].values) if _turbulent(res, s)]
        dm = dmd.sel(sample=turb) if turb else dmd
        spread = f" +/- {float(dm.std()):.3f}" if dm.size > 1 else " (one sample: no spread)"
        whole = k.size >= 32  # the claim is a statement over the whole matrix
        row(
            "C10",
            "over 32 samples: minimum Kalman RMSE 0.0606 (S26); DMD 0.207 +/- 0.032 (turbulent)",
            "0.0606 (S26); 0.207 +/- 0.032",
            f"{float(k.min()):.4f} ({str(k['sample'].values[i])}); {float(dm.mean()):.3f}"
            f"{spread} ({len(turb)} turbulent samples; {k.size} samples in all"
            + ("" if whole else f": {k.size} of the 32 samples, not judged")
            + ")",
            _agree(
                abs(float(k.min()) / v["C10"]["min_kalman"] - 1) < 0.25,
                abs(float(dm.mean()) / v["C10"]["dmd_turbulent_mean"] - 1) < 0.1,
            )
            if whole
            else "n.a.",
            "results: rmse_overall",
        )
    # C11: the paper's Table 4 is S6: judged there (else on the mean over samples, at most
    # "partly")
    row("C11", "", "", *_claim_c11(ds, prim, v["C11"]))
    return Table(
        "claims",
        "Claims C1-C11 of the paper: paper | ours | agreement",
        ["#", "claim", "paper", "ours", "agrees", "from"],
        rows,
        "Agreement: yes = same conclusion within the stated tolerance; partly = same direction, "
        "different size or definition; no = a different result; n.a. = input absent or too "
        "few samples to judge. The rules, claim by claim, each judged by the paper's own metric "
        "and case: C1 the number of modes equal and the first mode's energy within 5 points; "
        "C2 DMD and FFT within 0.3 % and DMD within 1 % of the paper's; C3 both within 3 % "
        "(partly within 6 %); C4 every eigenvalue inside the unit circle (partly within 1.001); "
        "C5 the error relative to the value below 9 % (the error relative to the motion is "
        "shown, not judged); C6 the reduction within 10 points of 73.2 % and the maximum below "
        "0.15 (both: yes; one: partly); C7 the heave correlation after 1640 s below 0.5; C8 "
        "DLC1's heave forecast error at 2 s below 5 % (the paper's Fig. 12; other DLCs are "
        "context); C9 rank 6 best and rank 3 worse than rank 6 beyond the 95 % t-interval of the "
        "paired differences (partly: rank 6 best only), judged over the matrix's samples and "
        "over noise seeds on the paper's DLC2 1600-1700 s window, the weaker verdict counting; "
        "C10 only over all 32 "
        "samples: minimum within 25 % and the turbulent DMD mean within 10 %; C11 at S6 "
        "(Table 4's sample): TTDspFA the largest share and within 10 points of 42.9 % (partly: "
        "largest only, or judged on other samples). C6 is computed from the stored DLC1 series: "
        "turning points are the extrema of the true heave, surge and pitch; the peak error is "
        "the mean |error| there.",
    )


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


def _claim_c9(res: xr.Dataset, an: xr.Dataset | None, prim: str) -> list:
    """C9 (rank 6 best, rank 3 worse): over the matrix's samples and over noise seeds.

    Two pieces of evidence, each judged by :func:`_c9_agreement`: the rank points of the
    results (paired over samples, one noise seed each) and the paper analysis's rank study on
    the paper's own window (DLC2 1600-1700 s, paired over noise seeds). The verdict is the
    weaker of the two where both exist.
    """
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
    if _has(an, "rw_rmse"):
        text, verdict = _c9_window(an)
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


def _claim_c11(ds: xr.Dataset, prim: str, ref: dict) -> list:
    """C11 (TTDspFA the largest error source, 42.9 % of Table 4's squared error): ours, verdict.

    Judged at S6 (Table 4's sample): yes if TTDspFA is the largest share and within 10
    percentage points of the paper's, partly if only the largest, no otherwise. Without S6,
    on the mean over the samples, and at most partly (another sample set).
    """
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
    pct = 100 * _f(k.sel(variable="TTDspFA"))
    is_top = top == ref["variable"]
    close = abs(pct - 100 * ref.get("share_kalman", 0.429)) < 10
    verdict = ("yes" if close else "partly") if is_top else "no"
    if not at_s6 and verdict == "yes":
        verdict = "partly"
    ours = (
        f"largest: {top}; TTDspFA {pct:.1f} % ({LABELS.get(prim, prim)}), "
        f"{100 * _f(d.sel(variable='TTDspFA')):.1f} % (DMD prior), {where}"
    )
    return [ours, verdict, "results: error_share"]


def _turbulent(res: xr.Dataset, sample: str) -> bool:
    from workbench.data.cases import get_case

    meta = sample_meta(res, sample)
    return meta["is_paper"] and get_case(meta["dlc"]).wind == "turbulent"


def _has(ds: xr.Dataset | None, name: str) -> bool:
    return ds is not None and name in ds.variables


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


_C6 = "KF (H = I, sigma = 0.5) cuts the turning-point peak error by 73.2 %; max < 0.15"


def _claim_c6_analysis(an: xr.Dataset, ref: dict) -> list:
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
        "C6",
        _C6,
        "73.2 %; < 0.15",
        f"{100 * red:.1f} %; max {mx:.3f} (DLC1 {win} s, KF on the constant rank-"
        f"{analysis_settings(an).get('rank', 6)} (A, B), heave/surge/pitch, normalized units)",
        _agree(100 * red > ref["reduction_pct"] - 10, mx < ref["max_error"]),
        "analysis: kf_truth, kf_meas, kf_est",
    ]


def _claim_c6(res: xr.Dataset, b: dict, ref: dict) -> list:
    from scipy.signal import find_peaks

    claim = _C6
    ds = at(res, b)
    if "estimate" not in ds:
        return ["C6", claim, "73.2 %; < 0.15", "no series stored", "n.a.", ""]
    dl1 = [s for s in _samples(ds) if sample_meta(res, s)["dlc"] == "DLC1"]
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
            "C6",
            claim,
            "73.2 %; < 0.15",
            f"{100 * red:.1f} %; max {mx:.3f} ({s}, W-DMD KF, normalized units)",
            _agree(100 * red > ref["reduction_pct"] - 10, mx < ref["max_error"]),
            "results: estimate, truth (series)",
        ]
    return ["C6", claim, "73.2 %; < 0.15", "no DLC1 series stored", "n.a.", ""]


# ---------------------------------------------------------------------------- beyond the paper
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
        f"Ablation - every estimator at {_base_label(res)} (overall RMSE, normalized)",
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
        f"Filter diagnosis - the adaptation at {_base_label(res)} (means over samples)",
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
        f"Uncertainty - each estimator's own sigma at {_base_label(res)} (means over samples)",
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
        p = _f(an["natural_period"].sel(dof=d))
        lo, hi = _f(an["natural_target_lo"].sel(dof=d)), _f(an["natural_target_hi"].sel(dof=d))
        rows.append(
            [
                d,
                p,
                f"{lo:.2f}-{hi:.2f}",
                "yes" if lo <= p <= hi else "NO",
                _f(an["natural_damping"].sel(dof=d)),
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


def study_tables(inp: Inputs) -> list[Table]:
    """The Optuna study: tuned vs default on train and held-out samples, and the best settings.

    Parameters
    ----------
    inp : Inputs
        Report inputs (a study export).

    Returns
    -------
    list of Table
        Empty without a study.
    """
    st = inp.study
    if st is None:
        return []
    out = []
    summary = json.loads(st.attrs.get("summary", "{}") or "{}")
    if "heldout_rmse" in st:
        h = st["heldout_rmse"]
        rows = [
            [str(s), _f(h.sel(setting=s, split="train")), _f(h.sel(setting=s, split="test"))]
            for s in map(str, h["setting"].values)
        ]
        ntr = st.sizes.get("train_sample", 0)
        nte = st.sizes.get("test_sample", 0)
        out.append(
            Table(
                "study_heldout",
                f"Optuna study {st.attrs.get('study_name', '')}: tuned vs default",
                ["settings", f"train ({ntr} samples)", f"held-out ({nte} samples)"],
                rows,
                "Mean overall RMSE of the primary filter (8 displacement channels). The study "
                "tuned on the train samples only; the held-out samples were never seen by it.",
            )
        )
    states = [str(s) for s in st["state"].values] if "state" in st else []
    params = [str(v)[6:] for v in st.data_vars if str(v).startswith("param_")]
    best = summary.get("best_trial")
    if best is not None and params:
        trow = st.sel(trial=best)
        rows = [[p, str(trow[f"param_{p}"].values)] for p in params]
        out.append(
            Table(
                "study_best",
                f"Best trial {best} of {len(states)} ({states.count('COMPLETE')} complete, "
                f"{states.count('PRUNED')} pruned)",
                ["parameter", "value"],
                rows,
                f"Ready to use: `python -m workbench {summary.get('best_overrides', '')}`",
            )
        )
    return out


def provenance(inp: Inputs) -> list[Table]:
    """Where every number comes from: input files, per-setting runs (commit, hash, data).

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    list of Table
    """
    rows = []
    for kind, path in inp.paths.items():
        ds = getattr(inp, kind)
        commit = str(ds.attrs.get("provenance_git_commit", ds.attrs.get("git_commit", "")))[:10]
        if not commit and "run_git_commit" in ds:
            commit = ",".join(sorted({str(v)[:10] for v in np.ravel(ds["run_git_commit"].values)}))
        dirty = ds.attrs.get("provenance_git_dirty", ds.attrs.get("git_dirty", ""))
        if "run_git_dirty" in ds:
            dirty = (
                "True" if "True" in {str(v) for v in np.ravel(ds["run_git_dirty"].values)} else ""
            )
        if str(dirty) == "True":
            commit = f"{commit} (uncommitted changes)"
        source = str(ds.attrs.get("source", ""))
        if not source and ds.attrs.get("config_yaml"):  # a study export: its base config
            import yaml

            source = str(
                (yaml.safe_load(ds.attrs["config_yaml"]) or {}).get("data", {}).get("source", "")
            )
        rows.append(
            [
                kind,
                str(path),
                source,
                str(ds.attrs.get("generator_version", "")),
                str(commit),
                str(ds.attrs.get("combined_at", ds.attrs.get("exported_at", ""))),
            ]
        )
    files = Table(
        "provenance_inputs",
        "Inputs of this report",
        ["input", "file", "data source", "generator", "commit", "written"],
        rows,
        "The built-in simulator is a reduced-physics approximation of OpenFAST "
        "(workbench.data.simulate); OpenFAST inputs name their files in data source.",
    )
    out = [files]
    res = inp.results
    if res is not None and "point" in res.dims and "run_hash" in res:
        prow = []
        for p in map(str, res["point"].values):
            s = {"point": p}
            g = res["run_git_dirty"].sel(point=p).values if "run_git_dirty" in res else ""
            prow.append(
                [
                    p,
                    setting(res, s, "status"),
                    int(np.isfinite(overall(res, s, "measure")).sum()),
                    setting(res, s, "protocol"),
                    setting(res, s, "model"),
                    setting(res, s, "rank"),
                    setting(res, s, "window"),
                    setting(res, s, "alpha"),
                    setting(res, s, "refresh"),
                    setting(res, s, "data"),
                    setting(res, s, "git_commit")[:10] + (" (dirty)" if str(g) == "True" else ""),
                    setting(res, s, "hash")[:12],
                    setting(res, s, "dir"),
                ]
            )
        out.append(
            Table(
                "provenance_points",
                "Runs behind every number (one per point of the sweep)",
                [
                    "point",
                    "status",
                    "samples",
                    "protocol",
                    "model",
                    "rank",
                    "window",
                    "alpha",
                    "refresh",
                    "data",
                    "commit",
                    "job hash",
                    "job directory",
                ],
                prow,
                "Each job's resolved configuration is stored in results.nc (run_config) and in "
                "its run.json; `python -m workbench.runs show <sweep>/<n>` prints it.",
            )
        )
    return out


def configurations(inp: Inputs) -> list[tuple[str, str]]:
    """The resolved configuration (YAML) of every job behind the report's numbers.

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    list of (str, str)
        (label, YAML) per point of the sweep (or per job), then the analysis job.
    """
    out = []
    res = inp.results
    if res is not None and "run_config" in res:
        cfg = res["run_config"]
        keep = [d for d in cfg.dims if d != "sample"]
        cfg = cfg.isel({d: 0 for d in cfg.dims if d == "sample"})
        if keep:
            stacked = cfg.stack(_job=keep)
            for i in range(stacked.sizes["_job"]):
                one = stacked.isel(_job=i)
                label = ", ".join(f"{d} = {one[d].item()}" for d in keep)
                out.append((f"results: {label}", str(one.item())))
        else:
            out.append(("results", str(cfg.item())))
    an = inp.analysis
    if an is not None and an.attrs.get("provenance_config_yaml"):
        out.append(("analysis (job=analysis)", str(an.attrs["provenance_config_yaml"])))
    return [(k, v) for k, v in out if v.strip()]
