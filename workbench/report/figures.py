"""The report's figures: the paper's Figures 5-19 and the studies beyond it, as PNG files.

Every figure is drawn from the stored inputs (:class:`~workbench.report.inputs.Inputs`) by one
small function of ``(inputs, out_dir)`` that writes ``out_dir/<name>.png`` and returns a
:class:`~workbench.report.document.Figure`, or raises :class:`_Skip` with one sentence naming
what to run when its data is absent. :func:`make_figures` draws them all in the order of
:data:`FIGURES` and collects the skipped ones.

Conventions: time series in physical units (the normalized estimates are converted back with the
job's ``scale_mean``/``scale_std``), heave/surge/pitch as the paper's three channels, matplotlib's
object-oriented API on the Agg canvas (no pyplot state), 110 dpi.
"""

from __future__ import annotations

import json
import re
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import xarray as xr

from workbench.data.schema import DT, units
from workbench.report.document import Figure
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
    sensitivity,
    setting,
)

DPI = 110
#: The paper's three channels of the time-series figures.
CHANNELS = ("PtfmHeave", "PtfmSurge", "PtfmPitch")
#: What to run for each missing input (the end of a skip sentence).
RUN_ANALYSIS = (
    f"run `{PAPER_COMMAND}` (or `python -m workbench +point=figures`) and pass its analysis.nc"
)
RUN_STUDY = "run `python -m workbench.tune` and pass its trials.nc"
_COLORS = {
    "truth": "black",
    "measure": "0.55",
    "dmd_prior": "tab:orange",
    "kf": "tab:blue",
    "stf": "tab:purple",
    "sage_husa": "tab:brown",
    "astkf": "tab:red",
    "adaptive": "darkgoldenrod",
    "rts": "tab:green",
    "physics_kf": "tab:cyan",
    "physics_oracle": "tab:gray",
    "kinematic_kf": "tab:olive",
    "random_walk_kf": "tab:pink",
    "lowpass": "0.3",
}
#: Optuna plots the report leaves out: the parallel-coordinate plot is unreadable at report
#: size and the pruner's intermediate values are one unlabelled line per trial (the study's
#: own tables and the optimisation history say the same better); Optuna's history duplicates
#: our study_history (which also marks the pruned trials and the defaults). They stay in the
#: study folder.
LEFT_OUT = frozenset({"parallel", "intermediate", "history"})  # history: study_history
_OPTUNA = {
    "history": "optimization history (`plot_optimization_history`)",
    "importances": "hyperparameter importances (`plot_param_importances`, fANOVA)",
    "parallel": "parallel-coordinate plot (`plot_parallel_coordinate`)",
    "contour": "contour of the two most important parameters (`plot_contour`)",
    "intermediate": "intermediate values of the pruner (`plot_intermediate_values`)",
    "pareto": "Pareto front (`plot_pareto_front`)",
}


_SOURCES = {"openfast": "OpenFAST", "builtin": "built-in simulator"}


class _Skip(Exception):
    """A figure whose input is absent; the message says what to run."""


# --------------------------------------------------------------------------- helpers


def _new(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (8.0, 4.5), **kw):
    """A matplotlib figure on the Agg canvas (no pyplot) and its axes."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def _legend_top(fig, a, ncols: int | None = None) -> None:
    """One legend for the whole figure, above the panels (never over the data)."""
    h, lab = a.get_legend_handles_labels()
    fig.legend(h, lab, loc="outside upper center", ncols=ncols or len(h), fontsize=8, frameon=False)


def _save(fig, out_dir: Path, name: str, caption: str) -> Figure:
    path = Path(out_dir) / f"{name}.png"
    fig.savefig(path, dpi=DPI)
    return Figure(name=name, caption=caption, path=path)


def _source(ds: xr.Dataset | None) -> str:
    """Caption sentence on the data source."""
    src = str(ds.attrs.get("source", "")) if ds is not None else ""
    if src == "builtin":
        return " Data: built-in simulator (an approximation of OpenFAST)."
    if src:
        return f" Data: {_SOURCES.get(src, src)} records."
    return ""


def _nice(name: str) -> str:
    """Display name of a channel (``PtfmHeave`` -> ``heave``)."""
    rate = name.endswith("_dot")
    n = name[:-4] if rate else name
    n = {"TTDspFA": "tower-top fore-aft", "RotSpeed": "rotor speed"}.get(n, n)
    n = n[4:].lower() if n.startswith("Ptfm") else n
    return f"{n} rate" if rate else n


def _ylabel(name: str) -> str:
    return f"{_nice(name)} ({units(name)})"


def _clip_divergence(a, truth: np.ndarray, run: np.ndarray, t: np.ndarray) -> str:
    """Keep the truth in view when a free run diverges; '' or a note for the title."""
    lo, hi = np.nanmin(truth), np.nanmax(truth)
    pad = max(hi - lo, 1e-12)
    far = np.abs(run - truth) > 3 * pad
    if not np.any(far):
        return ""
    a.set_ylim(lo - 1.5 * pad, hi + 1.5 * pad)
    return f"free run diverges from {t[int(np.argmax(far))]:.0f} s (axis clipped)"


def _label(est: str) -> str:
    return LABELS.get(est, est)


def _analysis(inputs: Inputs, *names: str) -> xr.Dataset:
    ds = inputs.analysis
    if ds is None:
        raise _Skip(f"needs the paper analyses: {RUN_ANALYSIS}.")
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise _Skip(
            f"the analysis input lacks {missing[0]!r} (written by another version): "
            f"rerun `python -m workbench +point=figures`."
        )
    return ds


def _settings(ds: xr.Dataset) -> dict:
    """The analysis settings (:func:`workbench.report.select.analysis_settings`)."""
    return analysis_settings(ds)


def _win(ds: xr.Dataset, key: str, default: tuple[float, float]) -> str:
    lo, hi = _settings(ds).get(key, default)
    return f"{lo:.0f}-{hi:.0f} s"


def _dlc(ds: xr.Dataset, i: int) -> str:
    """The regular (0) or stochastic (1) DLC of the analysis."""
    dlcs = [str(d) for d in np.atleast_1d(ds["dlc"].values)]
    if i >= len(dlcs):
        raise _Skip(f"the analysis holds only {dlcs}: {RUN_ANALYSIS}.")
    return dlcs[i]


def _dt(ds: xr.Dataset) -> float:
    return float(ds.attrs.get("dt", 0.025))


def _results(inputs: Inputs) -> xr.Dataset:
    if inputs.results is None:
        raise _Skip(f"needs estimation results: run `{PAPER_COMMAND}` and pass its results.nc.")
    return inputs.results


def _need(ds: xr.Dataset, *names: str) -> None:
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise _Skip(
            f"the results lack {missing[0]!r} (written by another version): "
            f"rerun `{PAPER_COMMAND}`."
        )


def _describe(results: xr.Dataset, sel: dict) -> str:
    """The settings of a selector in words (for captions)."""
    full = dict(sel)
    for d in results.dims:  # swept dims the selector leaves open are taken at index 0
        if d not in _DATA_DIMS and d not in full:
            full[d] = results[d].values[0] if d in results.coords else 0
    if not full and "point" in results.coords and results["point"].ndim == 0:
        full = {"point": str(results["point"].values)}
    head = ", ".join(f"{k} {v}" for k, v in full.items()) if full else "the stored setting"
    bits = []
    model, rank = setting(results, sel, "model"), setting(results, sel, "rank")
    if model:
        bits.append(f"{model.upper() if model != 'wdmd' else 'W-DMDc'} rank {rank}".strip())
    window = setting(results, sel, "window")
    if window:
        try:
            secs = f" ({int(window) * _dt(results):g} s)"
        except ValueError:
            secs = ""
        bits.append(f"window {window} snapshots{secs}")
    refresh = setting(results, sel, "refresh")
    if refresh == "threshold":
        bits.append(f"threshold refresh k = {setting(results, sel, 'threshold_k')}")
    elif refresh:
        bits.append(f"refresh {refresh}")
    alpha = setting(results, sel, "alpha")
    if alpha:
        bits.append(f"alpha = {alpha}")
    protocol = setting(results, sel, "protocol")
    if protocol:
        bits.append(f"model identified on the {protocol}")
    return f"{head} ({', '.join(bits)})" if bits else head


_DATA_DIMS = {"sample", "estimator", "variable", "group", "horizon", "step", "input"}


def _at(results: xr.Dataset, sel: dict) -> xr.Dataset:
    """:func:`~workbench.report.select.at`, any dimension left beyond the data's at index 0."""
    ds = at(results, sel)
    extra = [d for d in ds.dims if d not in _DATA_DIMS]
    return ds.isel({d: 0 for d in extra}) if extra else ds


def _sample_text(results: xr.Dataset, sample: str, t: np.ndarray | None = None) -> str:
    bits = []
    for c in ("dlc", "segment"):
        if c in results.coords and "sample" in results[c].dims:
            v = results[c].sel(sample=sample).item()
            bits.append(f"segment {v}" if c == "segment" else str(v))
    if t is not None and np.isfinite(t).any():
        bits.append(f"{np.nanmin(t):.0f}-{np.nanmax(t):.0f} s")
    return f"sample {sample}" + (f" ({', '.join(bits)})" if bits else "")


def _series(
    results: xr.Dataset, sel: dict, sample: str, estimators: list[str], channels=CHANNELS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(time, truth (step, ch), estimates (est, step, ch)) of one sample, physical units."""
    _need(results, "truth", "estimate", "time", "scale_mean", "scale_std")
    ds = _at(results, sel)
    where = _describe(results, sel)
    have = [str(s) for s in np.atleast_1d(ds["sample"].values)]
    if sample not in have:
        raise _Skip(
            f"needs sample {sample} at {where} (the results hold {_span(have)}): run "
            f"`{PAPER_COMMAND}`."
        )
    if "sample" in ds.dims:
        ds = ds.sel(sample=sample)
    have = [str(e) for e in ds["estimator"].values]
    missing = [e for e in estimators if e not in have]
    if missing:
        raise _Skip(f"the results lack the estimator {missing[0]!r}: run `{PAPER_COMMAND}`.")
    ch = list(channels)
    mean = ds["scale_mean"].sel(variable=ch).values
    std = ds["scale_std"].sel(variable=ch).values
    truth = ds["truth"].sel(variable=ch).transpose("step", "variable").values
    if not np.isfinite(truth).any():
        raise _Skip(
            f"the series of {sample} at {where} were not kept: rerun that job with "
            f"`series=all` (or `series=[{sample}]`)."
        )
    est = (
        ds["estimate"]
        .sel(estimator=estimators, variable=ch)
        .transpose("estimator", "step", "variable")
        .values
    )
    return ds["time"].values, truth * std + mean, est * std + mean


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


# --------------------------------------------------------------------------- paper figures


def fig05_wind(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 5: DLC2 hub-height wind over the record and the mean shear profile.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "wind_hub", "shear_speed")
    dlc = _dlc(ds, 1) if ds["dlc"].size > 1 else _dlc(ds, 0)
    fig, ax = _new(1, 2, (10.5, 3.9), width_ratios=[2.6, 1])
    t, u = ds["t_wind"].values, ds["wind_hub"].values
    ax[0, 0].plot(t, u, lw=0.6, color="tab:blue")
    ax[0, 0].axhline(np.mean(u), color="k", ls="--", lw=0.8, label=f"mean {np.mean(u):.2f} m/s")
    ax[0, 0].set(xlabel="time (s)", ylabel="hub-height wind speed (m/s)", xlim=(t[0], t[-1]))
    ax[0, 0].set_title(f"{dlc}: hub-height wind", fontsize=10)
    ax[0, 0].legend(loc="upper right", fontsize=8)
    h, s = ds["height"].values, ds["shear_speed"].values
    ax[0, 1].plot(s, h, color="tab:green")
    m = re.search(r"/ (\d+(?:\.\d+)?) m\)\^([\d.]+)", str(ds["shear_speed"].attrs.get("long_name")))
    if m:
        ax[0, 1].axhline(float(m.group(1)), color="0.5", ls=":", lw=0.8, label="hub height")
        ax[0, 1].legend(loc="lower right", fontsize=8)
    ax[0, 1].set(xlabel="mean wind speed (m/s)", ylabel="height above still water (m)")
    shear = f" (power law, exponent {m.group(2)})" if m else ""
    ax[0, 1].set_title("mean shear profile" + (f", α = {m.group(2)}" if m else ""), fontsize=10)
    cap = (
        f"Hub-height wind speed of the {dlc} record over 0-{t[-1]:.0f} s (4 Hz) and the mean "
        f"wind profile{shear}." + _source(ds)
    )
    return _save(fig, out_dir, "fig05_wind", cap)


def fig06_responses(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 6: heave, surge and pitch of DLC1 and DLC2 over the response window.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "response")
    fig, ax = _new(3, 1, (9, 7), sharex=True)
    t = ds["t_resp"].values
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        for j, d in enumerate(ds["dlc"].values):
            y = ds["response"].sel(dlc=d, channel=ch).values
            a.plot(t, y, lw=1.0, color=("tab:blue", "tab:red")[j % 2], label=str(d))
        a.set_ylabel(_ylabel(ch))
        a.grid(alpha=0.3)
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    dlcs = " vs ".join(str(d) for d in ds["dlc"].values)
    cap = (
        f"Platform heave, surge and pitch over {t[0]:.0f}-{t[-1]:.0f} s, {dlcs} (clean simulated "
        "states, physical units)." + _source(ds)
    )
    return _save(fig, out_dir, "fig06_responses", cap)


def _dmd_figure(inputs: Inputs, out_dir: Path, i: int, name: str, paper: str) -> Figure:
    ds = _analysis(inputs, "dmd_eig_re", "dmd_eig_im", "dmd_omega", "dmd_amp_heave")
    dlc = _dlc(ds, i)
    re_ = ds["dmd_eig_re"].sel(dlc=dlc).values
    im_ = ds["dmd_eig_im"].sel(dlc=dlc).values
    om = ds["dmd_omega"].sel(dlc=dlc).values
    amp = ds["dmd_amp_heave"].sel(dlc=dlc).values
    ok = np.isfinite(re_) & np.isfinite(im_)
    re_, im_, om, amp = re_[ok], im_[ok], om[ok], amp[ok]
    f0 = float(ds["dmd_freq_heave"].sel(dlc=dlc)) if "dmd_freq_heave" in ds else np.nan
    dom = np.isclose(np.abs(om), abs(f0), rtol=1e-6) if np.isfinite(f0) else np.zeros(om.size, bool)
    fig, ax = _new(1, 3, (13, 4.6), width_ratios=[1, 1, 1.5])
    span = max(np.max(np.abs(im_)) * 1.25, 1e-3)
    arcs = (np.linspace(0, 2 * np.pi, 721), np.linspace(-2 * span, 2 * span, 2001))
    for a, th in zip(ax[0, :2], arcs, strict=True):
        a.plot(np.cos(th), np.sin(th), color="0.6", lw=0.8, label="unit circle")
        a.scatter(re_[~dom], im_[~dom], s=22, color="tab:blue", label="DMD eigenvalues", zorder=3)
        if dom.any():
            a.scatter(
                re_[dom],
                im_[dom],
                s=40,
                color="tab:red",
                marker="D",
                zorder=4,
                label=f"dominant heave pair (ω = {abs(f0):.3f} rad/s)",
            )
        a.set(xlabel="Re λ", ylabel="Im λ")
        a.grid(alpha=0.3)
    ax[0, 0].set_aspect("equal")
    ax[0, 0].set(xlim=(-1.15, 1.15), ylim=(-1.15, 1.15))
    ax[0, 0].set_title("eigenvalues on the unit circle", fontsize=10)
    x_lo = min(np.min(re_), np.cos(span))
    width = 1.0 - x_lo
    ax[0, 1].set(xlim=(x_lo - 0.15 * width, 1 + 0.15 * width), ylim=(-span, span))
    ax[0, 1].set_title("zoom near λ = 1 (axes not to scale)", fontsize=10)
    ax[0, 1].ticklabel_format(useOffset=False)
    ax[0, 1].tick_params(axis="x", labelrotation=30)
    _legend_top(fig, ax[0, 1])
    a = ax[0, 2]
    pos = (om >= 0) & (amp > 0)
    floor = float(np.min(amp[pos])) / 3 if pos.any() else 1e-6
    a.vlines(om[pos], floor, amp[pos], color="tab:blue", lw=1.2)
    a.scatter(om[pos], amp[pos], s=22, color="tab:blue", zorder=3)
    a.set_yscale("log")
    a.set_ylim(bottom=floor)
    if np.isfinite(f0):
        a.axvline(
            abs(f0), color="tab:red", ls="--", lw=1, label=f"dominant ω = {abs(f0):.3f} rad/s"
        )
        a.legend(loc="upper right", fontsize=8)
    a.set(xlabel="ω = Im ln(λ) / Δt (rad/s)", ylabel="|b| |Φ_heave| (-, log scale)")
    a.set_xlim(left=-0.05, right=max(3.3, float(np.max(om[pos], initial=0)) * 1.05))
    a.set_title("heave-weighted mode amplitudes (ω ≥ 0)", fontsize=10)
    a.grid(alpha=0.3)
    win = _win(ds, "freq_window", (1600, 1700)) if i == 0 else _win(ds, "welch_window", (200, 1800))
    cap = (
        f"{paper}: full-rank DMD of the 16 clean, z-scored states of {dlc} over {win}: eigenvalues "
        f"(left, zoom in the middle) and heave-weighted mode amplitudes against the mode "
        f"frequency; dominant heave frequency {abs(f0):.4f} rad/s." + _source(ds)
    )
    return _save(fig, out_dir, name, cap)


def fig07_dmd_dlc1(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 7: DMD eigenvalues and heave-weighted amplitudes of DLC1.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _dmd_figure(inputs, out_dir, 0, "fig07_dmd_dlc1", "Fig. 7")


def _spectrum(inputs, out_dir, name, var, coord, peak, i, ylabel, title, window, paper):
    ds = _analysis(inputs, var, peak)
    dlc = _dlc(ds, i)
    w, y = ds[coord].values, ds[var].sel(dlc=dlc).values
    pk = float(ds[peak].sel(dlc=dlc))
    fig, ax = _new(1, 1, (8, 4))
    a = ax[0, 0]
    a.plot(w, y, color="tab:blue", lw=1.2, label=title)
    a.axvline(pk, color="tab:red", ls="--", lw=1, label=f"peak ω = {pk:.3f} rad/s")
    top = w[np.nonzero(y > 1e-3 * np.nanmax(y))[0][-1]] if np.nanmax(y) > 0 else w[-1]
    a.set(xlabel="angular frequency ω (rad/s)", ylabel=ylabel, xlim=(0, min(w[-1], 1.3 * top)))
    a.set_ylim(bottom=0)  # x: up to where the spectrum falls below 1e-3 of its peak, and a bit
    a.legend(loc="upper right", fontsize=8)
    a.grid(alpha=0.3)
    cap = f"{paper}: {title} of {dlc} over {window}, peak at {pk:.4f} rad/s." + _source(ds)
    return _save(fig, out_dir, name, cap)


def fig08_fft(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 8: FFT amplitude spectrum of DLC1 heave with its peak.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "fft_amp")
    win = _win(ds, "freq_window", (1600, 1700))
    return _spectrum(
        inputs,
        out_dir,
        "fig08_fft",
        "fft_amp",
        "f_fft",
        "fft_peak",
        0,
        "heave FFT amplitude (m)",
        "FFT amplitude of heave (Hann window, zero-padded)",
        win,
        "Fig. 8",
    )


def fig09_singular_values(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 9: singular values and cumulative energy of the snapshot matrix, both DLCs.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "sv", "sv_energy")
    cut = float(_settings(ds).get("energy", 0.95))
    fig, ax = _new(1, 2, (10, 4))
    k = ds["sv_index"].values
    notes = []
    for j, d in enumerate(ds["dlc"].values):
        c = ("tab:blue", "tab:red")[j % 2]
        e = ds["sv_energy"].sel(dlc=d).values
        r = int(k[np.argmax(e >= cut)]) if (e >= cut).any() else len(k)
        notes.append(f"{d}: {r}")
        ax[0, 0].semilogy(k, ds["sv"].sel(dlc=d).values, "o-", ms=4, color=c, label=str(d))
        ax[0, 1].plot(k, e, "o-", ms=4, color=c, label=f"{d} (r = {r} for {cut:.0%})")
    ax[0, 1].axhline(cut, color="k", ls="--", lw=0.8, label=f"{cut:.0%} energy")
    ax[0, 0].set(xlabel="index i", ylabel="singular value σ_i (-)")
    ax[0, 1].set(xlabel="number of modes r", ylabel="cumulative energy Σσ² / total (-)")
    ax[0, 1].set_ylim(top=1.02)
    for a in ax[0]:
        a.set_xticks(k[::2] if len(k) > 10 else k)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="best")
    cap = (
        f"Fig. 9: singular values (log scale) and cumulative energy of the snapshot matrix of the "
        f"16 clean, z-scored states over {_win(ds, 'svd_window', (1685, 1700))}; modes needed for "
        f"{cut:.0%} energy: {', '.join(notes)}." + _source(ds)
    )
    return _save(fig, out_dir, "fig09_singular_values", cap)


def fig10_AB(inputs: Inputs, out_dir: Path) -> Figure:  # noqa: N802
    """Fig. 10: heat maps of the identified A (16 x 16) and B (16 x 2).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "A", "B")
    A, B = ds["A"].values, ds["B"].values
    rows = [_short(str(n)) for n in ds["row"].values]
    cols = [_short(str(n)) for n in ds["col"].values]
    ins = [str(n) for n in ds["input"].values]
    from matplotlib.colors import SymLogNorm

    dropped = [n for n in ins if n in str(ds.attrs.get("rom_dropped_inputs", "[]"))]
    ins = [f"{n}\n(dropped)" if n in dropped else n for n in ins]
    fig, ax = _new(1, 2, (12.5, 6.4), width_ratios=[16, 3.6])
    for a, M, xt, title in ((ax[0, 0], A, cols, "A"), (ax[0, 1], B, ins, "B")):
        v = float(np.nanmax(np.abs(M))) or 1.0
        kw = (
            {"vmin": -v, "vmax": v}
            if title == "A"
            else {"norm": SymLogNorm(v / 100, vmin=-v, vmax=v)}
        )
        im = a.imshow(M, cmap="RdBu_r", aspect="auto", interpolation="nearest", **kw)
        a.set_xticks(range(len(xt)), xt, rotation=90 if title == "A" else 0, fontsize=7)
        a.set_yticks(range(len(rows)), rows, fontsize=7)
        a.set_title(f"{title} ({M.shape[0]} x {M.shape[1]})", fontsize=10)
        a.set_xlabel("input" if title == "B" else "state (column)")
        scale = "" if title == "A" else ", symmetric log"
        fig.colorbar(im, ax=a, shrink=0.8, label=f"{title} entry (normalized, -{scale})")
    for (i, j), b in np.ndenumerate(B):  # 32 numbers: written in their cells
        ax[0, 1].text(j, i, f"{b:.2g}", ha="center", va="center", fontsize=6)
    ax[0, 0].set_ylabel("state (row)")
    rank = _settings(ds).get("rank", "")
    drop = ""
    if dropped:
        drop = (
            f" Inputs dropped from the fit (constant over the window, their column is zero): "
            f"{', '.join(dropped)}."
        )
    cap = (
        f"Fig. 10: state matrix A and input matrix B of the rank-{rank} DMDc identified on the "
        f"{_dlc(ds, 0)} window {_win(ds, 'rom_window', (1685, 1700))} (z-scored states and inputs;"
        f" diverging colour scales centred at 0; B's symmetric-log, linear within 1 % of its "
        f"largest entry, with every entry written in its cell).{drop}" + _source(ds)
    )
    return _save(fig, out_dir, "fig10_AB", cap)


def _short(name: str) -> str:
    """Compact state label for ticks (``PtfmHeave_dot`` -> ``Heave_dot``)."""
    return name[4:] if name.startswith("Ptfm") else name


def fig11_rom(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 11: constant-(A, B) free run against the truth, heave, surge and pitch.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "rom_truth", "rom_pred")
    t = ds["t_rom"].values
    fig, ax = _new(3, 1, (9, 7), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        a.plot(t, ds["rom_truth"].sel(channel=ch), color="k", lw=1.4, label="truth")
        a.plot(
            t,
            ds["rom_pred"].sel(channel=ch),
            "--",
            color="tab:red",
            lw=1.2,
            label="constant-(A, B) free run",
        )
        bits = []
        if "rom_rel_err_value" in ds:
            bits.append(f"{float(ds['rom_rel_err_value'].sel(channel=ch)):.3g} x the value")
        if "rom_rel_err" in ds:
            bits.append(f"RMS {float(ds['rom_rel_err'].sel(channel=ch)):.3g} x the variation")
        note = _clip_divergence(
            a, ds["rom_truth"].sel(channel=ch).values, ds["rom_pred"].sel(channel=ch).values, t
        )
        if note:
            bits.append(note)
        if bits:
            a.set_title(f"{_nice(ch)} free-run error: {'; '.join(bits)}", fontsize=9)
        a.set_ylabel(_ylabel(ch))
        a.grid(alpha=0.3)
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    rel = ""
    if "rom_rel_err" in ds:
        rel = "; RMS error relative to the channel's variation: " + ", ".join(
            f"{_nice(c)} {float(ds['rom_rel_err'].sel(channel=c)):.1%}" for c in CHANNELS
        )
    cap = (
        f"Fig. 11: free run of the constant rank-{_settings(ds).get('rank', '')} DMDc model "
        f"identified on {_dlc(ds, 0)} {_win(ds, 'rom_window', (1685, 1700))}, from the first "
        f"snapshot of that window, against the clean truth (errors in the panel titles: mean "
        f"|error| / mean |truth|{rel})." + _source(ds)
    )
    return _save(fig, out_dir, "fig11_rom", cap)


def _forecast(inputs, out_dir, name, i, panels, paper) -> Figure:
    ds = _analysis(inputs, "fc_truth", "fc_pred")
    dlc = _dlc(ds, i)
    st = _settings(ds)
    n_tr = int(st.get("forecast_train", 600))
    t0 = float(st.get("forecast_start", 1600.0))
    dt = _dt(ds)
    k = ds["fc_step"].values
    fig, ax = _new(len(panels), 1, (9, 2.8 * len(panels) + 0.7))
    for a, (ch, end) in zip(ax[:, 0], panels, strict=True):
        m = k <= end
        a.axvspan(k[0], n_tr, color="0.92", label=f"training ({n_tr} snapshots)")
        a.plot(
            k[m],
            ds["fc_truth"].sel(dlc=dlc, channel=ch).values[m],
            color="k",
            lw=1.3,
            label="truth",
        )
        pred = ds["fc_pred"].sel(dlc=dlc, channel=ch).values
        a.plot(
            k[m & (k < n_tr)],
            pred[m & (k < n_tr)],
            "--",
            color="tab:blue",
            lw=1.1,
            label="DMD reconstruction",
        )
        a.plot(
            k[m & (k >= n_tr)],
            pred[m & (k >= n_tr)],
            "--",
            color="tab:red",
            lw=1.1,
            label="DMD forecast",
        )
        a.axvline(n_tr, color="0.3", lw=1)
        a.set(xlim=(k[0], end), ylabel=_ylabel(ch))
        a.set_xlabel(f"step k (Δt = {dt:g} s, k = 0 at {t0:.0f} s)")
        a.set_title(f"{dlc} {_nice(ch)}: forecast steps {n_tr}-{end}", fontsize=10)
        a.grid(alpha=0.3)
    _legend_top(fig, ax[0, 0])
    rank = st.get("forecast_rank") or st.get("rank", 6)
    rk = f"{rank:.0%} energy" if isinstance(rank, float) and rank < 1 else f"rank {rank}"
    runs = ", ".join(f"{_nice(c)} to step {e}" for c, e in panels)
    err = ds["fc_rel_err"].sel(dlc=dlc, fc_horizon=2.0)
    e2 = ", ".join(f"{_nice(c)} {100 * float(err.sel(channel=c)):.0f} %" for c, _ in panels)
    cap = (
        f"{paper}: DMD (no input, {rk}) fitted on the first {n_tr} clean, z-scored snapshots of "
        f"{dlc} from {t0:.0f} s; blue: its reconstruction with optimal amplitudes, red: the "
        f"forecast from the last training snapshot ({runs}); the vertical line is the end of "
        f"the training window. The forecast starts from the last snapshot's projection onto the "
        f"{rk} modes (what an online twin knows), the reconstruction from amplitudes fitted to "
        "the whole window: the step between the two lines at the vertical line is that "
        "difference, not a jump of the forecast. RMS forecast error over the first 2 s, "
        f"relative to the training std: {e2}." + _source(ds)
    )
    return _save(fig, out_dir, name, cap)


def fig12_forecast_dlc1(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 12: DMD heave reconstruction and forecast of DLC1.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _forecast(inputs, out_dir, "fig12_forecast_dlc1", 0, [("PtfmHeave", 1499)], "Fig. 12")


def fig13_kf(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 13: KF estimate, measurement and truth of heave, surge and pitch.

    The paper's set-up when the analysis holds it (a plain KF on the constant rank-6 (A, B) of
    DLC1 1685-1700 s, H = I, sigma = 0.5, turning points of the truth marked); else the
    windowed-DMDc KF of the results on S1 (labelled so).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    if inputs.analysis is not None and "kf_est" in inputs.analysis.variables:
        return _fig13_constant_model(inputs.analysis, out_dir)
    res = _results(inputs)
    sel = base(res)
    t, truth, est = _series(res, sel, "S1", ["measure", "kf"])
    fig, ax = _new(3, 1, (9, 7.2), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        a.plot(t, est[0, :, i], color=_COLORS["measure"], lw=0.7, alpha=0.6, label="measurement")
        a.plot(t, truth[:, i], color="k", lw=1.4, label="truth")
        a.plot(t, est[1, :, i], color=_COLORS["kf"], lw=1.1, label="KF estimate")
        a.set_ylabel(_ylabel(ch))
        a.grid(alpha=0.3)
        rms = [np.sqrt(np.nanmean((est[k, :, i] - truth[:, i]) ** 2)) for k in (0, 1)]
        a.set_title(
            f"{_nice(ch)} RMS error ({units(ch)}): measurement {rms[0]:.3g}, KF {rms[1]:.3g}",
            fontsize=9,
        )
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 13: standard Kalman filter on the windowed-DMDc prior vs the noisy measurement and "
        f"the truth, {_sample_text(res, 'S1', t)}, {_describe(res, sel)}; physical units."
        + _source(res)
    )
    return _save(fig, out_dir, "fig13_kf", cap)


def _fig13_constant_model(an: xr.Dataset, out_dir: Path) -> Figure:
    """Fig. 13 on the paper's set-up (the analysis' constant-model KF), turning points marked."""
    from workbench.report.tables import turning_point_errors

    t = an["t_rom"].values
    fig, ax = _new(3, 1, (9, 7.2), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        tr, m, k = (an[v].sel(channel=ch).values for v in ("kf_truth", "kf_meas", "kf_est"))
        idx, em, ek = turning_point_errors(tr, m, k)
        a.plot(t, m, color=_COLORS["measure"], lw=0.7, alpha=0.6, label="measurement")
        a.plot(t, tr, color="k", lw=1.4, label="truth")
        a.plot(t, k, color=_COLORS["kf"], lw=1.1, label="KF estimate")
        a.scatter(t[idx], tr[idx], s=14, color="tab:red", zorder=4, label="turning points")
        a.set_ylabel(f"{_nice(ch)} (normalized)")
        a.grid(alpha=0.3)
        red = 100 * (1 - ek.mean() / em.mean()) if em.size else float("nan")
        a.set_title(
            f"{_nice(ch)}: turning-point |error| measurement {em.mean():.3f}, KF {ek.mean():.3f}"
            f" ({red:.0f} % less; KF max {ek.max():.3f})",
            fontsize=9,
        )
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 13 (the paper's set-up): standard Kalman filter with H = I on the constant "
        f"rank-6 (A, B) of DLC1 {t[0]:.0f}-{t[-1] + DT:.0f} s, the states measured with white "
        "noise of sigma = 0.5 (normalized units), Q the model's residual covariance, "
        "R = 0.25 I; red dots: turning points of the truth, where C6 measures the peak error."
        + _source(an)
    )
    return _save(fig, out_dir, "fig13_kf", cap)


def fig14_welch(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 14: Welch PSD of DLC2 heave with its peak.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "welch_psd")
    win = _win(ds, "welch_window", (200, 1800))
    nper = _settings(ds).get("welch_nperseg", "")
    return _spectrum(
        inputs,
        out_dir,
        "fig14_welch",
        "welch_psd",
        "f_welch",
        "welch_peak",
        1,
        "heave PSD (m² s/rad)",
        f"Welch PSD of heave ({nper} samples per segment)",
        win,
        "Fig. 14",
    )


def fig15_dmd_dlc2(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 15: DMD eigenvalues and heave-weighted amplitudes of DLC2.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _dmd_figure(inputs, out_dir, 1, "fig15_dmd_dlc2", "Fig. 15")


def fig16_fixed_model(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 16: one fixed (A, B) run over DLC2 against the truth, identification window shaded.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "fixed_truth", "fixed_pred")
    st = _settings(ds)
    t = ds["t_fixed"].values
    n_tr = int(st.get("forecast_train", 600))
    t_id = t[min(n_tr, t.size) - 1]
    split = float(st.get("fixed_split", 1640.0))
    corr = ""
    if "fixed_corr" in ds:
        corr = "; ".join(
            f"{s}: r = {float(v):.2f}"
            for s, v in zip(ds["fixed_span"].values, ds["fixed_corr"].values, strict=True)
        )
    fig, ax = _new(3, 1, (9, 7.6), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        a.axvspan(t[0], t_id, color="0.9", label="identification window")
        a.axvline(split, color="0.4", ls=":", lw=1)
        a.plot(t, ds["fixed_truth"].sel(channel=ch), color="k", lw=1.2, label="truth")
        a.plot(
            t,
            ds["fixed_pred"].sel(channel=ch),
            "--",
            color="tab:red",
            lw=1.1,
            label="fixed-(A, B) free run",
        )
        if i == 0:
            a.plot([], [], ":", color="0.4", lw=1, label=f"{split:.0f} s")
        note = _clip_divergence(
            a, ds["fixed_truth"].sel(channel=ch).values, ds["fixed_pred"].sel(channel=ch).values, t
        )
        if note:
            a.set_title(f"{_nice(ch)}: {note}", fontsize=9)
        a.set_ylabel(_ylabel(ch))
        a.grid(alpha=0.3)
    _legend_top(fig, ax[0, 0])
    if corr:
        ax[0, 0].set_title(f"heave correlation with the truth - {corr}", fontsize=8)
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 16: one rank-{st.get('rank', '')} DMDc model identified on the first {n_tr} "
        f"snapshots of {_dlc(ds, 1)} from {t[0]:.0f} s (shaded) and run with the measured inputs "
        f"to {t[-1]:.0f} s (dotted line: {split:.0f} s); heave correlation per span: {corr}."
        + _source(ds)
    )
    return _save(fig, out_dir, "fig16_fixed_model", cap)


def fig17_forecast_dlc2(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 17: DMD forecasts of DLC2 heave (to step 850) and surge (to step 1000).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _forecast(
        inputs,
        out_dir,
        "fig17_forecast_dlc2",
        1,
        [("PtfmHeave", 850), ("PtfmSurge", 1000)],
        "Fig. 17",
    )


def _std_series(results: xr.Dataset, sel: dict, sample: str, estimator: str):
    """(step, ch) posterior standard deviation of one estimator (physical), or None."""
    if "estimate_std" not in results:
        return None
    ds = _at(results, sel)
    if "sample" in ds.dims:
        ds = ds.sel(sample=sample)
    sd = ds["estimate_std"].sel(estimator=estimator, variable=list(CHANNELS))
    sd = sd.transpose("step", "variable").values
    return sd if np.isfinite(sd).any() else None


def _rank_series(inputs: Inputs, ranks: tuple[int, ...], sample: str):
    res = _results(inputs)
    prim = primary(res)
    sels = _rank_sels(res, ranks)
    if not sels:
        raise _Skip(
            f"needs results at ranks {', '.join(map(str, ranks))} (a rank sensitivity): "
            f"run `{PAPER_COMMAND}` (or `python -m workbench +sweep=rank`)."
        )
    got, skipped, last = [], [], None
    for r, sel in sels:
        try:
            t, truth, est = _series(res, sel, sample, ["measure", prim])
        except _Skip as exc:
            skipped.append(r)
            last = exc
            continue
        got.append((r, sel, t, truth, est))
    if not got:
        raise last or _Skip(f"no rank has series of {sample}: run `{PAPER_COMMAND}`.")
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
    except _Skip as exc:
        raise _Skip(f"{exc} The paper's window itself: {RUN_ANALYSIS}.") from None
    idx = [CHANNELS.index(c) for c in CHANNELS]
    t, truth = got[0][2], got[0][3]
    items = [(r, est[1][:, idx], _std_series(res, sel, "S5", prim)) for r, sel, _, _, est in got]
    where = (
        f"{_sample_text(res, 'S5', t)} (the stored 40 s segment; the paper's 1600-1700 s "
        f"window is in the paper analysis: {RUN_ANALYSIS}); other settings as "
        f"{_describe(res, got[-1][1])}"
    )
    return _RankView(t, truth, got[0][4][0], items, prim, where, skipped, res)


def _rank_view_analysis(an: xr.Dataset, ranks: tuple[int, ...]) -> _RankView:
    ch = list(CHANNELS)
    have = [int(r) for r in an["rw_rank"].values]
    use = [r for r in ranks if r in have]
    if not use:
        raise _Skip(f"the analysis has ranks {have}, not {list(ranks)}.")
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


def fig18_ranks(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 18: primary-filter estimates at ranks 3, 4 and 6 against the truth (DLC2 1600-1700 s).

    One column per rank (the paper's panels a-c), one row per channel; from the paper
    analysis's rank study (:mod:`workbench.rank_window`), else from the stored S5 segment.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis, else the results).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    v = _rank_view(inputs, (3, 4, 6))
    fig, ax = _new(3, len(v.ranks), (4.6 * len(v.ranks) + 1, 7.6), sharex=True, sharey="row")
    for j, (r, est, _) in enumerate(v.ranks):
        for i, ch in enumerate(CHANNELS):
            a = ax[i, j]
            a.plot(v.t, v.meas[:, i], color="0.6", lw=0.5, alpha=0.5, label="measurement")
            a.plot(v.t, v.truth[:, i], color="k", lw=1.3, label="truth")
            a.plot(v.t, est[:, i], color="tab:red", lw=0.9, label=f"{_label(v.primary)} estimate")
            e, m = _rms(est[:, i] - v.truth[:, i]), _rms(v.meas[:, i] - v.truth[:, i])
            a.set_title(f"rank {r}: {_nice(ch)} RMS error {e:.3g} (meas. {m:.3g})", fontsize=9)
            a.grid(alpha=0.3)
            if j == 0:
                a.set_ylabel(_ylabel(ch))
        ax[-1, j].set_xlabel("time (s)")
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set_xlim(v.t[0], v.t[-1])
    miss = f" Ranks not in the inputs: {v.skipped}." if v.skipped else ""
    cap = (
        f"Fig. 18: {_label(v.primary)} estimates (W-DMDc prior, L = 100, refreshed as set) at "
        f"ranks {', '.join(str(r) for r, _, _ in v.ranks)} (columns) vs the truth (black) and "
        f"the noisy measurement (grey), {v.where}; RMS errors in physical units over the "
        f"window.{miss}" + _source(v.source)
    )
    return _save(fig, out_dir, "fig18_ranks", cap)


def fig19_errors(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 19: primary-filter estimation error against time at ranks 3 and 6 (DLC2 1600-1700 s).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis, else the results).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    v = _rank_view(inputs, (3, 6))
    colors = {3: "tab:blue", 6: "tab:red"}
    fig, ax = _new(3, len(v.ranks), (6.5 * len(v.ranks), 7.2), sharex=True, sharey="row")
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
                f"rank {r}: {_nice(ch)} RMS {_rms(e):.3g} (measurement {_rms(em):.3g})",
                fontsize=9,
            )
            a.grid(alpha=0.3)
            if j == 0:
                a.set_ylabel(f"{_nice(ch)} error ({units(ch)})")
        ax[-1, j].set_xlabel("time (s)")
    _legend_top(fig, ax[0, 0])
    ax[-1, 0].set_xlim(v.t[0], v.t[-1])
    miss = f" Ranks not in the inputs: {v.skipped}." if v.skipped else ""
    cap = (
        f"Fig. 19: estimation error ({_label(v.primary)} estimate - truth) at ranks "
        f"{', '.join(str(r) for r, _, _ in v.ranks)} (columns), {v.where}; physical units; "
        "grey: the raw measurement's error, the reference; shaded: the filter's own +-2 sigma "
        f"(estimate_std), which a consistent filter's error leaves 4.6 % of the time.{miss}"
        + _source(v.source)
    )
    return _save(fig, out_dir, "fig19_errors", cap)


# --------------------------------------------------------------------------- beyond the paper


def _boxes(a, groups: list[list[np.ndarray]], names: list[str], colors: list[str]) -> None:
    """Grouped box plots: ``groups[i][j]`` the values of series ``j`` at x position ``i``."""
    from matplotlib.patches import Patch

    n = len(names)
    width = 0.75 / n
    rng = np.random.default_rng(0)
    for j in range(n):
        pos = np.arange(len(groups)) + (j - (n - 1) / 2) * width
        data = [g[j] for g in groups]
        a.boxplot(
            data,
            positions=pos,
            widths=width * 0.85,
            patch_artist=True,
            showfliers=False,
            boxprops={"facecolor": colors[j], "alpha": 0.35, "edgecolor": colors[j]},
            medianprops={"color": colors[j], "lw": 2},
            whiskerprops={"color": colors[j]},
            capprops={"color": colors[j]},
        )
        for p, d in zip(pos, data, strict=True):
            x = p + rng.uniform(-0.25, 0.25, len(d)) * width
            a.scatter(x, d, s=9, color=colors[j], alpha=0.45, lw=0, zorder=3)
    a.legend(
        handles=[
            Patch(facecolor=c, alpha=0.5, edgecolor=c, label=n)
            for n, c in zip(names, colors, strict=True)
        ],
        fontsize=8,
        loc="best",
    )


_SENS = {
    "rank": "DMDc rank",
    "window": "identification window (snapshots)",
    "alpha": "forgetting / significance alpha",
    "threshold": "model refresh rule",
}


def _sens(inputs: Inputs, out_dir: Path, name: str) -> Figure:
    res = _results(inputs)
    fig_name = f"sens_{name}"
    pairs = sensitivity(res, name)
    if name == "threshold":  # the base rule (refresh every) first
        pairs = sorted(pairs, key=lambda p: p[0].startswith("threshold"))
    if len(pairs) < 2:
        raise _Skip(
            f"the results do not vary the {name}: run `{PAPER_COMMAND}` "
            f"(or `python -m workbench +sweep={name}`)."
        )
    prim = primary(res)
    ests = [e for e in ("measure", "dmd_prior", prim) if e in res["estimator"].values]
    sels = [s for _, s in pairs]
    keep = common_samples(res, sels, prim)
    if not keep:
        raise _Skip(f"no sample has a {prim} result at every {name}: run `{PAPER_COMMAND}`.")
    groups = []
    for sel in sels:
        row = []
        for e in ests:
            v = overall(res, sel, e)
            row.append(v.sel(sample=[s for s in keep if s in v["sample"].values]).values)
        groups.append(row)
    fig, ax = _new(1, 1, (max(6.0, 1.6 * len(pairs) + 2), 4.6))
    a = ax[0, 0]
    _boxes(a, groups, [_label(e) for e in ests], [_COLORS.get(e, "tab:gray") for e in ests])
    a.set_xticks(range(len(pairs)), [lab for lab, _ in pairs])
    a.set(xlabel=_SENS[name], ylabel="overall RMSE, 8 displacement channels (normalized, -)")
    a.set_ylim(bottom=0)
    a.grid(axis="y", alpha=0.3)
    a.set_title(f"{name} sensitivity over {len(keep)} common samples", fontsize=10)
    base_sel = base(res)
    cap = (
        f"Overall RMSE (8 displacement channels, normalized units) of the measurement, the DMD "
        f"prior and {_label(prim)} against the {name}, boxes over the {len(keep)} samples common "
        f"to all settings ({_span(keep)}; dots: individual samples); the other settings as "
        f"{_describe(res, base_sel)}." + _source(res)
    )
    return _save(fig, out_dir, fig_name, cap)


def _span(samples: list[str]) -> str:
    return ", ".join(samples) if len(samples) <= 8 else f"{samples[0]}...{samples[-1]}"


def sens_rank(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE against the DMDc rank (spread over samples).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _sens(inputs, out_dir, "rank")


def sens_window(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE against the identification window (spread over samples).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _sens(inputs, out_dir, "window")


def sens_alpha(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE against the filter's alpha (spread over samples).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _sens(inputs, out_dir, "alpha")


def sens_threshold(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE against the model refresh rule (spread over samples).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    return _sens(inputs, out_dir, "threshold")


def ablation(inputs: Inputs, out_dir: Path) -> Figure:
    """Mean and standard deviation of the overall RMSE per estimator at the base point.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    res = _results(inputs)
    sel = base(res)
    prim = primary(res)
    ests = [str(e) for e in np.atleast_1d(res["estimator"].values)]
    # the variants' own priors are in the ablation table; the figure keeps the primary's
    ests = [e for e in ests if not e.endswith("_prior") or e == "dmd_prior"]
    vals = [overall(res, sel, e).values for e in ests]
    if not any(v.size for v in vals):
        raise _Skip(f"no finite overall RMSE at {_describe(res, sel)}: run `{PAPER_COMMAND}`.")
    n = max(v.size for v in vals)
    fig, ax = _new(1, 1, (max(7.0, 1.0 * len(ests) + 1.5), 4.6))
    a = ax[0, 0]
    x = np.arange(len(ests))
    mean = np.array([np.mean(v) if v.size else np.nan for v in vals])
    std = np.array([np.std(v, ddof=1) if v.size > 1 else 0.0 for v in vals])
    colors = [_COLORS.get(e, "tab:gray") for e in ests]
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
    a.set_xticks(x, [_label(e) for e in ests], rotation=20, ha="right")
    a.set(ylabel="overall RMSE, 8 channels (normalized)", xlabel="estimator")
    a.set_ylim(bottom=0)
    a.grid(axis="y", alpha=0.3)
    a.set_title(f"estimators at the base setting, {n} samples (mean ± std)", fontsize=10)
    cap = (
        f"Overall RMSE (8 displacement channels, normalized units) per estimator, mean ± standard "
        f"deviation over {n} samples (dots: individual samples), at {_describe(res, sel)}; "
        f"{_label(prim)} (the primary filter) outlined; the physics KF, a steady-state KF on the "
        "simulator's own linearisation driven causally by the measured waves and wind, is a "
        "reference with model knowledge the data-driven filters lack." + _source(res)
    )
    return _save(fig, out_dir, "ablation", cap)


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
        xpos = i + (j - (n - 1) / 2) * 0.75 / n  # as _boxes places series j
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


def protocols(inputs: Inputs, out_dir: Path) -> Figure:
    """Overall RMSE of the DMD prior and the primary filter under the three protocols.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    res = _results(inputs)
    b = base(res)
    why = (
        f"needs the truth/measurement/estimate protocol points of the paper sweep: run "
        f"`{PAPER_COMMAND}`."
    )
    if "point" not in res.dims or "run_protocol" not in res:
        raise _Skip(why)
    ref = {k: setting(res, b, k) for k in _PROTOCOL_KEYS if f"run_{k}" in res}
    found = []
    for proto in ("truth", "measurement", "estimate"):
        pts = points_with(res, protocol=proto, **ref)
        if pts:
            p = b["point"] if b.get("point") in pts else pts[0]
            found.append((proto, {"point": p}))
    if len(found) < 2:
        raise _Skip(why)
    prim = primary(res)
    ests = [e for e in ("dmd_prior", prim) if e in res["estimator"].values]
    keep = common_samples(res, [s for _, s in found], prim)
    if not keep:
        raise _Skip(why)
    groups = [[overall(res, s, e).sel(sample=keep).values for e in ests] for _, s in found]
    fig, ax = _new(1, 1, (7, 4.6))
    a = ax[0, 0]
    _boxes(a, groups, [_label(e) for e in ests], [_COLORS.get(e, "tab:gray") for e in ests])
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
        f"{_label(prim)} when the windowed model is identified on the clean truth, the noisy "
        f"measurement or the filter's own estimate, over the {len(keep)} common samples "
        f"({_span(keep)}; log scale); other settings as {_describe(res, b)}.{clip}" + _source(res)
    )
    return _save(fig, out_dir, "protocols", cap)


def forecast_skill(inputs: Inputs, out_dir: Path) -> Figure:
    """Relative forecast error against the horizon at the base point, DLC1 vs the others.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the results are used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    res = _results(inputs)
    _need(res, "forecast_error")
    sel = base(res)
    ds = _at(res, sel)
    fe = ds["forecast_error"]
    if "sample" not in fe.dims:
        fe = fe.expand_dims(sample=[str(ds["sample"].values)])
    fe = fe.transpose("sample", "horizon")
    ok = np.isfinite(fe.values).any(axis=1)
    fe = fe.isel(sample=np.nonzero(ok)[0])
    if fe.sizes["sample"] == 0:
        raise _Skip(f"no forecast errors at {_describe(res, sel)}: run `{PAPER_COMMAND}`.")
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
    fig, ax = _new(1, 1, (7, 4.4))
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
        f"Forecast skill: {long} (percent), against the horizon, at {_describe(res, sel)}; line: "
        "median over samples, band: interquartile range." + _source(res)
    )
    return _save(fig, out_dir, "forecast_skill", cap)


def natural_periods(inputs: Inputs, out_dir: Path) -> Figure:
    """Natural periods of the built-in simulator against the target ranges per DOF.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the analysis is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _analysis(inputs, "natural_period", "natural_target_lo", "natural_target_hi")
    per = ds["natural_period"].values
    if not np.isfinite(per).any():
        raise _Skip(
            "natural periods exist only for the built-in simulator (the analysis is of OpenFAST "
            "records): run `python -m workbench +point=figures data=builtin` for them."
        )
    dofs = [str(d) for d in ds["dof"].values]
    lo, hi = ds["natural_target_lo"].values, ds["natural_target_hi"].values
    y = np.arange(len(dofs))[::-1]
    fig, ax = _new(1, 1, (7.5, 4.2))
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
        "(points) against the target ranges it was tuned to (bars)." + _source(ds)
    )
    return _save(fig, out_dir, "natural_periods", cap)


# --------------------------------------------------------------------------- Optuna study


def _study(inputs: Inputs) -> xr.Dataset:
    ds = inputs.study
    if ds is None:
        raise _Skip(f"needs an Optuna study export: {RUN_STUDY}.")
    if not [v for v in ds.data_vars if str(v).startswith("objective_")]:
        raise _Skip(f"the study export holds no objective: {RUN_STUDY}.")
    return ds


def _directions(ds: xr.Dataset) -> list[str]:
    try:
        return [str(d).upper() for d in json.loads(str(ds.attrs.get("directions", "[]")))]
    except json.JSONDecodeError:
        return []


def study_history(inputs: Inputs, out_dir: Path) -> Figure:
    """Objective against the trial number (best so far, pruned trials marked).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the study is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _study(inputs)
    objs = [str(v) for v in ds.data_vars if str(v).startswith("objective_")]
    dirs = _directions(ds) or ["MINIMIZE"] * len(objs)
    state = np.asarray(ds["state"].values).astype(str) if "state" in ds else None
    trial = ds["trial"].values
    fig, ax = _new(len(objs), 1, (8, 3.8 * len(objs) + 0.3), sharex=True)
    for a, name, d in zip(ax[:, 0], objs, dirs, strict=False):
        v = ds[name].values.astype(float)
        done = state == "COMPLETE" if state is not None else np.isfinite(v)
        pruned = state == "PRUNED" if state is not None else np.zeros_like(done)
        a.scatter(trial[done], v[done], s=18, color="tab:blue", label="complete trial", zorder=3)
        if (pruned & np.isfinite(v)).any():
            m = pruned & np.isfinite(v)
            a.scatter(
                trial[m],
                v[m],
                marker="x",
                s=30,
                color="tab:gray",
                label="pruned (last reported value)",
                zorder=3,
            )
        if done.any() and len(objs) == 1:
            vv = np.where(done, v, np.inf if d == "MINIMIZE" else -np.inf)
            best = np.minimum.accumulate(vv) if d == "MINIMIZE" else np.maximum.accumulate(vv)
            ok = np.isfinite(best)
            a.step(trial[ok], best[ok], where="post", color="tab:red", label="best so far")
        if "heldout_rmse" in ds and name == "objective_rmse" and "default" in ds["setting"]:
            ref = float(ds["heldout_rmse"].sel(setting="default", split="train"))
            a.axhline(ref, color="k", ls="--", lw=0.8, label=f"default settings ({ref:.4f})")
        long = str(ds[name].attrs.get("long_name", name))
        a.set(ylabel=f"{name.removeprefix('objective_')} (normalized, -)")
        a.set_title(long, fontsize=9)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    ax[-1, 0].set_xlabel("trial number")
    n_done = int((state == "COMPLETE").sum()) if state is not None else len(trial)
    n_pr = int((state == "PRUNED").sum()) if state is not None else 0
    cap = (
        f"Optuna study `{ds.attrs.get('study_name', '')}`: objective (mean overall RMSE of the "
        f"training samples, 8 displacement channels, normalized) per trial, {n_done} complete and "
        f"{n_pr} pruned of {len(trial)} trials; dashed: the default settings on the same samples."
    )
    return _save(fig, out_dir, "study_history", cap)


def _log_ticks(x: np.ndarray):
    """At least three readable ticks on a log axis over the values (None: no finite values).

    Matplotlib's LogLocator leaves a single tick on a span of less than a decade (a study's
    0.6-1.8 range of ``r0_scale``); 1-2-5 steps are used, then finer ones.
    """
    from matplotlib.ticker import FixedLocator

    x = x[np.isfinite(x) & (x > 0)]
    if not x.size:
        return None
    lo, hi = float(x.min()), float(x.max())  # ticks inside the data: always in view
    for mant in ((1, 2, 5), (1, 2, 3, 5), (1, 1.5, 2, 3, 5, 7), tuple(range(1, 10))):
        ticks = [m * 10.0**e for e in range(-6, 7) for m in mant]
        inside = [t for t in ticks if lo <= t <= hi]
        if len(inside) > 8:  # several decades: the default locator reads well
            return None
        if len(inside) >= 3:
            return FixedLocator(inside)
    return FixedLocator(inside) if inside else None


def study_params(inputs: Inputs, out_dir: Path) -> Figure:
    """Small multiples of the objective against each tuned parameter.

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the study is used).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    ds = _study(inputs)
    obj = next(str(v) for v in ds.data_vars if str(v).startswith("objective_"))
    params = [str(v) for v in ds.data_vars if str(v).startswith("param_")]
    if not params:
        raise _Skip(f"the study export holds no param_* variables: {RUN_STUDY}.")
    try:
        space = {s["name"]: s for s in json.loads(str(ds.attrs.get("search_space", "[]")))}
    except (json.JSONDecodeError, TypeError, KeyError):
        space = {}
    state = np.asarray(ds["state"].values).astype(str) if "state" in ds else None
    y = ds[obj].values.astype(float)
    done = (state == "COMPLETE") if state is not None else np.isfinite(y)
    best = int(np.nanargmin(np.where(done, y, np.nan))) if done.any() else None
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    rng = np.random.default_rng(0)
    ncols = 3
    nrows = -(-len(params) // ncols)
    fig, ax = _new(nrows, ncols, (11, 2.9 * nrows + 0.3), sharey=True)
    for k, p in enumerate(params):
        a = ax[k // ncols, k % ncols]
        name = p.removeprefix("param_")
        x = ds[p].values
        spec = space.get(name, {})
        categorical = x.dtype.kind in "OUS" or spec.get("type") == "categorical"
        if categorical:
            cats = [_cat(c) for c in (spec.get("choices") or sorted({_cat(v) for v in x}))]
            xs = np.array([cats.index(_cat(v)) if _cat(v) in cats else np.nan for v in x], float)
            xs = xs + rng.uniform(-0.12, 0.12, xs.size)
            a.set_xticks(range(len(cats)), cats)
            a.set_xlim(-0.5, len(cats) - 0.5)
        else:
            xs = x.astype(float)
            if spec.get("log"):
                a.set_xscale("log")
                a.xaxis.set_major_locator(_log_ticks(xs) or LogLocator(subs=(1.0, 2.0, 5.0)))
                a.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                a.xaxis.set_minor_formatter(NullFormatter())
        m = done & np.isfinite(xs)
        a.scatter(xs[m], y[m], s=14, color="tab:blue", alpha=0.7, label="complete trial")
        if best is not None and np.isfinite(xs[best]):
            a.scatter(
                xs[best], y[best], marker="*", s=140, color="tab:red", zorder=4, label="best trial"
            )
        if "default" in spec and spec["default"] is not None:
            dv = spec["default"]
            if categorical:
                dv = cats.index(_cat(dv)) if _cat(dv) in cats else None
            if dv is not None:
                a.axvline(float(dv), color="k", ls=":", lw=0.8, label="default")
        a.set_xlabel(str(spec.get("key", name)))
        a.grid(alpha=0.3)
        if k % ncols == 0:
            a.set_ylabel(f"{obj.removeprefix('objective_')} (-)")
    for k in range(len(params), nrows * ncols):
        ax[k // ncols, k % ncols].set_visible(False)
    ax[0, 0].legend(fontsize=7, loc="upper right")
    cap = (
        f"Optuna study `{ds.attrs.get('study_name', '')}`: objective (training RMSE, normalized) "
        f"of the complete trials against each tuned parameter (star: best trial, dotted: the "
        f"default); trials where a parameter is inactive (e.g. threshold_k with refresh every) "
        "are absent from its panel."
    )
    return _save(fig, out_dir, "study_params", cap)


def _cat(v: object) -> str:
    """A categorical value as text (``3``, ``3.0`` and ``"3"`` alike)."""
    try:
        return f"{float(v):g}"
    except (TypeError, ValueError):
        return str(v)


def study_plots(inputs: Inputs, out_dir: Path) -> list[Figure]:
    """Copies of the study's own Optuna PNGs (``<trials.nc dir>/plots/*.png``).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the study and its path are used).
    out_dir : Path
        Where the copies go (``study_optuna_<stem>.png``).

    Returns
    -------
    list of Figure
        Empty when there is no study or no plots folder.
    """
    if inputs.study is None or "study" not in inputs.paths:
        return []
    folder = Path(inputs.paths["study"]).parent / "plots"
    out = []
    name = inputs.study.attrs.get("study_name", "")
    for png in sorted(folder.glob("*.png")) if folder.is_dir() else []:
        if png.stem in LEFT_OUT:  # unreadable at report size; our own figures show it better
            continue
        fname = f"study_optuna_{png.stem}"
        dest = Path(out_dir) / f"{fname}.png"
        shutil.copyfile(png, dest)
        what = _OPTUNA.get(png.stem, f"`{png.stem}` plot")
        cap = f"Optuna's own matplotlib visualisation of study `{name}`: {what}."
        out.append(Figure(name=fname, caption=cap, path=dest))
    return out


# --------------------------------------------------------------------------- all of them


#: (name, function) of every figure, in the report's order.
def _trailing_mean(v: np.ndarray, win: int) -> np.ndarray:
    """Mean of the last ``win`` finite values at each step (fewer at the start)."""
    ok = np.isfinite(v)
    c = np.concatenate([[0.0], np.cumsum(np.where(ok, v, 0.0))])
    n = np.concatenate([[0], np.cumsum(ok)])
    lo = np.maximum(np.arange(1, v.size + 1) - win, 0)
    cnt = n[1:] - n[lo]
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(cnt > 0, (c[1:] - c[lo]) / cnt, np.nan)


def consistency(inputs: Inputs, out_dir: Path) -> Figure:
    """NIS and NEES per degree of freedom over time for each filter variant (one sample).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (results with the ``nis`` and ``nees`` series).
    out_dir : Path
        Where the PNG goes.

    Returns
    -------
    Figure
    """
    from workbench.estimate.diagnostics import chi2_band

    res = _results(inputs)
    _need(res, "nis", "nees", "time")
    ds = _at(res, base(res))
    kept = [str(s) for s in np.atleast_1d(ds["sample"].values)]
    kept = (
        [s for s in kept if np.isfinite(ds["nees"].sel(sample=s)).any()]
        if "sample" in ds.dims
        else kept
    )
    if not kept:
        raise _Skip(
            f"no sample has NEES series at {_describe(res, base(res))}: run `{PAPER_COMMAND}`."
        )
    sample = "S5" if "S5" in kept else kept[0]
    one = ds.sel(sample=sample) if "sample" in ds.dims else ds
    known = ("kf", "stf", "sage_husa", "astkf", "adaptive")
    variants = [e for e in known if e in one["estimator"].values]
    t = one["time"].values
    win = 40  # 1 s at 40 Hz
    fig, ax = _new(2, 1, (9, 6.2), sharex=True)
    q = int(np.isfinite(one["estimate"].sel(estimator="measure")).any("step").sum())
    for a, name, dof in ((ax[0, 0], "nis", q), (ax[1, 0], "nees", 16)):
        for e in variants:
            v = one[name].sel(estimator=e).values.astype(float)
            m = _trailing_mean(v, win)
            a.plot(t, m, lw=1.0, color=_COLORS.get(e), label=_label(e))
        lo, hi = chi2_band(win * dof)
        a.axhspan(lo, hi, color="0.85", zorder=0, label="95 % band, consistent filter")
        a.set_yscale("log")
        from matplotlib.ticker import LogLocator, ScalarFormatter

        a.yaxis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
        a.yaxis.set_major_formatter(ScalarFormatter())  # 0.5, 1, 2, 5, ... readable on a log axis
        a.set_ylabel(f"{name.upper()} per dof, 1 s mean")
        a.grid(alpha=0.3, which="both")
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    _legend_top(fig, ax[0, 0])
    cap = (
        f"Consistency over time, {sample} at {_describe(res, base(res))}: trailing 1 s means of "
        "the normalised innovation squared (top, per measured row) and of the normalised "
        "estimation error squared (bottom, per state; the truth is used for scoring only) of "
        "each filter variant; grey: the 95 % band of a 1 s mean for a consistent filter "
        "(independent steps). NIS near 1 with NEES far above 1 is a filter whose P is too "
        "small in a way its innovations do not reveal (docs/astkf_diagnosis.md)." + _source(res)
    )
    return _save(fig, out_dir, "consistency", cap)


FIGURES: list[tuple[str, Callable[[Inputs, Path], Figure]]] = [
    ("fig05_wind", fig05_wind),
    ("fig06_responses", fig06_responses),
    ("fig07_dmd_dlc1", fig07_dmd_dlc1),
    ("fig08_fft", fig08_fft),
    ("fig09_singular_values", fig09_singular_values),
    ("fig10_AB", fig10_AB),
    ("fig11_rom", fig11_rom),
    ("fig12_forecast_dlc1", fig12_forecast_dlc1),
    ("fig13_kf", fig13_kf),
    ("fig14_welch", fig14_welch),
    ("fig15_dmd_dlc2", fig15_dmd_dlc2),
    ("fig16_fixed_model", fig16_fixed_model),
    ("fig17_forecast_dlc2", fig17_forecast_dlc2),
    ("fig18_ranks", fig18_ranks),
    ("fig19_errors", fig19_errors),
    ("sens_rank", sens_rank),
    ("sens_window", sens_window),
    ("sens_alpha", sens_alpha),
    ("sens_threshold", sens_threshold),
    ("ablation", ablation),
    ("consistency", consistency),
    ("protocols", protocols),
    ("forecast_skill", forecast_skill),
    ("natural_periods", natural_periods),
    ("study_history", study_history),
    ("study_params", study_params),
]


def make_figures(inputs: Inputs, out_dir: Path) -> tuple[list[Figure], list[tuple[str, str]]]:
    """Draw every figure whose data is present.

    Parameters
    ----------
    inputs : Inputs
        The report inputs.
    out_dir : Path
        Folder of the PNGs (created).

    Returns
    -------
    figures : list of Figure
        The figures drawn, in the order of :data:`FIGURES`, then the study's Optuna PNGs.
    skipped : list of (str, str)
        (figure name, one sentence naming what to run) of those whose input is missing.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: list[Figure] = []
    skipped: list[tuple[str, str]] = []
    for name, make in FIGURES:
        try:
            figures.append(make(inputs, out_dir))
        except _Skip as exc:
            skipped.append((name, str(exc)))
    figures += study_plots(inputs, out_dir)
    return figures, skipped
