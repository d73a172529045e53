"""The paper's Tables 1-4, the paper's numbers beside ours.

Table 1 the load-case matrix (input statistics), Table 2 the response statistics of DLC1 and
DLC2, Table 3 the overall RMSE per sample (with the comparison under the paper's truth
protocol), Table 4 the RMSE per state variable of S6. The paper's numbers come from
:func:`workbench.reference.paper`.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.data.schema import units
from workbench.reference import paper
from workbench.report.document import Table
from workbench.report.inputs import PAPER_COMMAND, Inputs, MissingInput
from workbench.report.select import (
    LABELS,
    at,
    base,
    overall,
    points_with,
    primary,
    sample_meta,
    setting,
)
from workbench.report.tables.common import PRETTY, base_label, sample_names, scalar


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
    for s in sample_names(ds):
        smp = sample_meta(res, s)
        p = smp["paper"]
        ours = [float("nan")] * 4
        if has:
            m = ds["input_mean"].sel(sample=s)
            sd = ds["input_std"].sel(sample=s)
            ours = [
                scalar(m.sel(input="Wind1VelX")),
                scalar(sd.sel(input="Wind1VelX")),
                scalar(m.sel(input="Wave1Elev")),
                scalar(sd.sel(input="Wave1Elev")),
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
                    scalar(m.isel(span=0)),
                    scalar(m.isel(span=1)),
                    ref[dlc]["std"][j],
                    scalar(s.isel(span=0)),
                    scalar(s.isel(span=1)),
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
    same = _same_protocol(res, b, prim)  # ours under the paper's (truth) protocol, if run
    rows = _table3_rows(res, b, prim, same)
    return Table(
        "table3",
        f"Table 3 - overall RMSE per sample ({base_label(res)}), paper | ours",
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


def _table3_rows(res: xr.Dataset, b: dict, prim: str, same: dict) -> list[list]:
    """Table 3's rows: one per sample with a result, then the mean over them."""
    ref = paper()["table3"]["rows"]
    rows, acc = [], []
    has_kin = "kinematic_kf" in [str(e) for e in res["estimator"].values]
    kin_all = overall(res, b, "kinematic_kf") if has_kin else None
    for s in sample_names(res):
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
    return rows


def _pick(da: xr.DataArray, s: str) -> float:
    vals = [str(v) for v in np.atleast_1d(da["sample"].values)]
    return scalar(da.sel(sample=s)) if s in vals else float("nan")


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
    if sample not in sample_names(ds):  # the paper's numbers are S6's: no other sample beside them
        raise MissingInput(
            f"Table 4 is the paper's sample {sample}, which these results do not hold "
            f"(they hold {', '.join(sample_names(ds)[:6])}); run a sweep over {sample} (e.g. "
            f"`{PAPER_COMMAND}`)"
        )
    rows = []
    for v in ref["order"]:
        r = ref["rows"][v]
        ours = [scalar(ds["rmse"].sel(sample=sample, estimator=e, variable=v)) for e in _cols(prim)]
        rows.append([PRETTY[v], r["measure"], ours[0], r["dmd"], ours[1], r["kalman"], ours[2]])
    r = ref["rows"]["Overall"]
    ours = [
        scalar(ds["rmse_overall"].sel(sample=sample, estimator=e, group="displacements"))
        for e in _cols(prim)
    ]
    rows.append(["Overall", r["measure"], ours[0], r["dmd"], ours[1], r["kalman"], ours[2]])
    return Table(
        "table4",
        f"Table 4 - sample {sample}, RMSE per state variable ({base_label(res)}), paper | ours",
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
