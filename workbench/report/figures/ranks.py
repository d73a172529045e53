"""The paper's Figures 18-19: the primary filter at several DMDc ranks over one window.

Both figures draw the same rank view: the paper's window (DLC2 1600-1700 s) from the analysis'
rank study (``rw_*``, :mod:`workbench.rank_window`), else the results' stored S5 segment at the
points of a rank sensitivity.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from workbench.data.schema import units
from workbench.report.document import Figure
from workbench.report.figures.common import (
    CHANNELS,
    RUN_ANALYSIS,
    Skip,
    at_setting,
    channel_label,
    describe,
    estimator_label,
    figure,
    legend_top,
    need_results,
    new_figure,
    nice,
    physical_series,
    sample_text,
    save,
    source_note,
)
from workbench.report.inputs import PAPER_COMMAND, Inputs
from workbench.report.select import primary, sensitivity


def _rank_sels(results: xr.Dataset, ranks: tuple[int, ...]) -> list[tuple[int, dict]]:
    """(rank, selector) of the rank sensitivity for the given ranks (those present)."""
    out = []
    for label, sel in sensitivity(results, "rank"):
        try:
            r = int(float(label.rsplit(" ", 1)[-1]))
        except ValueError:
            continue
        if r in ranks:
            out.append((r, sel))
    return out


def _std_series(results: xr.Dataset, sel: dict, sample: str, estimator: str):
    """(step, ch) posterior standard deviation of one estimator (physical), or None."""
    if "estimate_std" not in results:
        return None
    ds = at_setting(results, sel)
    if "sample" in ds.dims:
        ds = ds.sel(sample=sample)
    sd = ds["estimate_std"].sel(estimator=estimator, variable=list(CHANNELS))
    sd = sd.transpose("step", "variable").values
    return sd if np.isfinite(sd).any() else None


def _rank_series(inputs: Inputs, ranks: tuple[int, ...], sample: str):
    res = need_results(inputs)
    prim = primary(res)
    sels = _rank_sels(res, ranks)
    if not sels:
        raise Skip(
            f"needs results at ranks {', '.join(map(str, ranks))} (a rank sensitivity): "
            f"run `{PAPER_COMMAND}` (or `python -m workbench +sweep=rank`)."
        )
    got, skipped, last = [], [], None
    for r, sel in sels:
        try:
            t, truth, est = physical_series(res, sel, sample, ["measure", prim])
        except Skip as exc:
            skipped.append(r)
            last = exc
            continue
        got.append((r, sel, t, truth, est))
    if not got:
        raise last or Skip(f"no rank has series of {sample}: run `{PAPER_COMMAND}`.")
    return res, prim, got, skipped


@dataclass
class _RankView:
    """Truth, measurement and the primary's estimates at several ranks over one window."""

    t: np.ndarray
    truth: np.ndarray  # (T, 3) physical
    meas: np.ndarray  # (T, 3)
    ranks: list[tuple[int, np.ndarray, np.ndarray | None]]  # (rank, est, std) physical
    primary: str
    where: str  # caption: the window and its settings
    skipped: list[int]
    source: xr.Dataset | None


def _rank_view(inputs: Inputs, ranks: tuple[int, ...]) -> _RankView:
    """The paper's window from the analysis (``rw_*``), else the results' S5 segment."""
    an = inputs.analysis
    if an is not None and "rw_est" in an.variables:
        return _rank_view_analysis(an, ranks)
    try:
        res, prim, got, skipped = _rank_series(inputs, ranks, "S5")
    except Skip as exc:
        raise Skip(f"{exc} The paper's window itself: {RUN_ANALYSIS}.") from None
    t, truth = got[0][2], got[0][3]
    items = [(r, est[1], _std_series(res, sel, "S5", prim)) for r, sel, _, _, est in got]
    where = (
        f"{sample_text(res, 'S5', t)} (the stored 40 s segment; the paper's 1600-1700 s "
        f"window is in the paper analysis: {RUN_ANALYSIS}); other settings as "
        f"{describe(res, got[-1][1])}"
    )
    return _RankView(t, truth, got[0][4][0], items, prim, where, skipped, res)


def _rank_view_analysis(an: xr.Dataset, ranks: tuple[int, ...]) -> _RankView:
    ch = list(CHANNELS)
    have = [int(r) for r in an["rw_rank"].values]
    use = [r for r in ranks if r in have]
    if not use:
        raise Skip(f"the analysis has ranks {have}, not {list(ranks)}.")
    items = []
    for r in use:
        est = an["rw_est"].sel(rw_rank=r, channel=ch).values
        std = an["rw_std"].sel(rw_rank=r, channel=ch).values
        items.append((r, est, std if np.isfinite(std).any() else None))
    a = an.attrs
    n = an.sizes.get("rw_seed", 1)
    where = (
        f"{a.get('rw_group', '')} {a.get('rw_start_s', 0):.0f}-{a.get('rw_end_s', 0):.0f} s "
        f"(the paper's window), {a.get('rw_protocol', '')} protocol, the first of {n} noise "
        "seed(s)"
    )
    return _RankView(
        an["t_rw"].values,
        an["rw_truth"].sel(channel=ch).values,
        an["rw_meas"].sel(channel=ch).values,
        items,
        str(a.get("rw_primary", "astkf")),
        where,
        [r for r in ranks if r not in have],
        an,
    )


def _rms(e: np.ndarray) -> float:
    return float(np.sqrt(np.nanmean(e**2)))


@figure("fig18_ranks")
def fig18_ranks(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 18: primary-filter estimates at ranks 3, 4 and 6 against the truth (DLC2 1600-1700 s).

    One column per rank (the paper's panels a-c), one row per channel; from the paper
    analysis's rank study (:mod:`workbench.rank_window`), else from the stored S5 segment.
    """
    v = _rank_view(inputs, (3, 4, 6))
    fig, ax = new_figure(3, len(v.ranks), (4.6 * len(v.ranks) + 1, 7.6), sharex=True, sharey="row")
    for j, (r, est, _) in enumerate(v.ranks):
        for i, ch in enumerate(CHANNELS):
            a = ax[i, j]
            a.plot(v.t, v.meas[:, i], color="0.6", lw=0.5, alpha=0.5, label="measurement")
            a.plot(v.t, v.truth[:, i], color="k", lw=1.3, label="truth")
            a.plot(
                v.t,
                est[:, i],
                color="tab:red",
                lw=0.9,
                label=f"{estimator_label(v.primary)} estimate",
            )
            e, m = _rms(est[:, i] - v.truth[:, i]), _rms(v.meas[:, i] - v.truth[:, i])
            a.set_title(f"rank {r}: {nice(ch)} RMS error {e:.3g} (meas. {m:.3g})", fontsize=9)
            a.grid(alpha=0.3)
            if j == 0:
                a.set_ylabel(channel_label(ch))
        ax[-1, j].set_xlabel("time (s)")
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set_xlim(v.t[0], v.t[-1])
    miss = f" Ranks not in the inputs: {v.skipped}." if v.skipped else ""
    cap = (
        f"Fig. 18: {estimator_label(v.primary)} estimates (W-DMDc prior, L = 100, refreshed as "
        f"set) at ranks {', '.join(str(r) for r, _, _ in v.ranks)} (columns) vs the truth (black) "
        f"and the noisy measurement (grey), {v.where}; RMS errors in physical units over the "
        f"window.{miss}" + source_note(v.source)
    )
    return save(fig, out_dir, "fig18_ranks", cap)


@figure("fig19_errors")
def fig19_errors(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 19: primary-filter estimation error against time at ranks 3 and 6 (DLC2 1600-1700 s)."""
    v = _rank_view(inputs, (3, 6))
    colors = {3: "tab:blue", 6: "tab:red"}
    fig, ax = new_figure(3, len(v.ranks), (6.5 * len(v.ranks), 7.2), sharex=True, sharey="row")
    for j, (r, est, sd) in enumerate(v.ranks):
        for i, ch in enumerate(CHANNELS):
            a = ax[i, j]
            a.axhline(0, color="k", lw=0.7)
            em, e = v.meas[:, i] - v.truth[:, i], est[:, i] - v.truth[:, i]
            a.plot(v.t, em, color="0.75", lw=0.5, label="measurement error", zorder=0)
            a.plot(v.t, e, color=colors.get(r, "tab:green"), lw=0.8, label="estimate error")
            if sd is not None:  # the filter's own +-2 sigma
                a.fill_between(
                    v.t,
                    -2 * sd[:, i],
                    2 * sd[:, i],
                    color="tab:orange",
                    alpha=0.2,
                    label="filter's +-2 sigma",
                )
            a.set_title(
                f"rank {r}: {nice(ch)} RMS {_rms(e):.3g} (measurement {_rms(em):.3g})",
                fontsize=9,
            )
            a.grid(alpha=0.3)
            if j == 0:
                a.set_ylabel(f"{nice(ch)} error ({units(ch)})")
        ax[-1, j].set_xlabel("time (s)")
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set_xlim(v.t[0], v.t[-1])
    miss = f" Ranks not in the inputs: {v.skipped}." if v.skipped else ""
    cap = (
        f"Fig. 19: estimation error ({estimator_label(v.primary)} estimate - truth) at ranks "
        f"{', '.join(str(r) for r, _, _ in v.ranks)} (columns), {v.where}; physical units; "
        "grey: the raw measurement's error, the reference; shaded: the filter's own +-2 sigma "
        f"(estimate_std), which a consistent filter's error leaves 4.6 % of the time.{miss}"
        + source_note(v.source)
    )
    return save(fig, out_dir, "fig19_errors", cap)
