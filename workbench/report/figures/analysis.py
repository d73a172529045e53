"""The paper's Figures 5-17: the records, their spectra and the identified models.

Each is drawn from one window of the paper analysis (analysis.nc, written by
``python -m workbench +point=figures`` or the paper sweep): the wind and responses (Figs. 5-6),
the DMD spectra of DLC1 and DLC2 (Figs. 7 and 15), the FFT and Welch spectra (Figs. 8 and 14),
the singular values (Fig. 9), the identified A and B (Fig. 10), free runs and forecasts of the
models (Figs. 11, 12, 16 and 17) and the Kalman filter of Fig. 13 (on the analysis' constant
model, else on the results' S1).
"""

from __future__ import annotations

import re
from pathlib import Path

import numpy as np
import xarray as xr

from workbench.data.schema import DT, units
from workbench.report.document import Figure
from workbench.report.figures.common import (
    CHANNELS,
    COLORS,
    channel_label,
    describe,
    dlc_of,
    dt_of,
    figure,
    legend_top,
    need_analysis,
    need_results,
    new_figure,
    nice,
    physical_series,
    sample_text,
    save,
    source_note,
    window_text,
)
from workbench.report.inputs import Inputs
from workbench.report.select import analysis_settings, base, stored_attr


def _clip_divergence(a, truth: np.ndarray, run: np.ndarray, t: np.ndarray) -> str:
    """Keep the truth in view when a free run diverges; '' or a note for the title."""
    lo, hi = np.nanmin(truth), np.nanmax(truth)
    pad = max(hi - lo, 1e-12)
    far = np.abs(run - truth) > 3 * pad
    if not np.any(far):
        return ""
    a.set_ylim(lo - 1.5 * pad, hi + 1.5 * pad)
    return f"free run diverges from {t[int(np.argmax(far))]:.0f} s (axis clipped)"


@figure("fig05_wind")
def fig05_wind(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 5: DLC2 hub-height wind over the record and the mean shear profile."""
    ds = need_analysis(inputs, "wind_hub", "shear_speed")
    dlc = dlc_of(ds, 1) if ds["dlc"].size > 1 else dlc_of(ds, 0)
    fig, ax = new_figure(1, 2, (10.5, 3.9), width_ratios=[2.6, 1])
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
        f"wind profile{shear}." + source_note(ds)
    )
    return save(fig, out_dir, "fig05_wind", cap)


@figure("fig06_responses")
def fig06_responses(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 6: heave, surge and pitch of DLC1 and DLC2 over the response window."""
    ds = need_analysis(inputs, "response")
    fig, ax = new_figure(3, 1, (9, 7), sharex=True)
    t = ds["t_resp"].values
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        for j, d in enumerate(ds["dlc"].values):
            y = ds["response"].sel(dlc=d, channel=ch).values
            a.plot(t, y, lw=1.0, color=("tab:blue", "tab:red")[j % 2], label=str(d))
        a.set_ylabel(channel_label(ch))
        a.grid(alpha=0.3)
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    dlcs = " vs ".join(str(d) for d in ds["dlc"].values)
    cap = (
        f"Platform heave, surge and pitch over {t[0]:.0f}-{t[-1]:.0f} s, {dlcs} (clean simulated "
        "states, physical units)." + source_note(ds)
    )
    return save(fig, out_dir, "fig06_responses", cap)


def _dmd_figure(inputs: Inputs, out_dir: Path, i: int, name: str, paper: str) -> Figure:
    ds = need_analysis(inputs, "dmd_eig_re", "dmd_eig_im", "dmd_omega", "dmd_amp_heave")
    dlc = dlc_of(ds, i)
    re_ = ds["dmd_eig_re"].sel(dlc=dlc).values
    im_ = ds["dmd_eig_im"].sel(dlc=dlc).values
    om = ds["dmd_omega"].sel(dlc=dlc).values
    amp = ds["dmd_amp_heave"].sel(dlc=dlc).values
    ok = np.isfinite(re_) & np.isfinite(im_)
    re_, im_, om, amp = re_[ok], im_[ok], om[ok], amp[ok]
    f0 = float(ds["dmd_freq_heave"].sel(dlc=dlc)) if "dmd_freq_heave" in ds else np.nan
    dom = np.isclose(np.abs(om), abs(f0), rtol=1e-6) if np.isfinite(f0) else np.zeros(om.size, bool)
    fig, ax = new_figure(1, 3, (13, 4.6), width_ratios=[1, 1, 1.5])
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
    legend_top(fig, ax[0, 1])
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
    win = window_text(ds, "freq_window") if i == 0 else window_text(ds, "welch_window")
    cap = (
        f"{paper}: full-rank DMD of the 16 clean, z-scored states of {dlc} over {win}: eigenvalues "
        f"(left, zoom in the middle) and heave-weighted mode amplitudes against the mode "
        f"frequency; dominant heave frequency {abs(f0):.4f} rad/s." + source_note(ds)
    )
    return save(fig, out_dir, name, cap)


@figure("fig07_dmd_dlc1")
def fig07_dmd_dlc1(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 7: DMD eigenvalues and heave-weighted amplitudes of DLC1."""
    return _dmd_figure(inputs, out_dir, 0, "fig07_dmd_dlc1", "Fig. 7")


def _spectrum(inputs, out_dir, name, var, coord, peak, i, ylabel, title, window, paper):
    ds = need_analysis(inputs, var, peak)
    dlc = dlc_of(ds, i)
    w, y = ds[coord].values, ds[var].sel(dlc=dlc).values
    pk = float(ds[peak].sel(dlc=dlc))
    fig, ax = new_figure(1, 1, (8, 4))
    a = ax[0, 0]
    a.plot(w, y, color="tab:blue", lw=1.2, label=title)
    a.axvline(pk, color="tab:red", ls="--", lw=1, label=f"peak ω = {pk:.3f} rad/s")
    top = w[np.nonzero(y > 1e-3 * np.nanmax(y))[0][-1]] if np.nanmax(y) > 0 else w[-1]
    a.set(xlabel="angular frequency ω (rad/s)", ylabel=ylabel, xlim=(0, min(w[-1], 1.3 * top)))
    a.set_ylim(bottom=0)  # x: up to where the spectrum falls below 1e-3 of its peak, and a bit
    a.legend(loc="upper right", fontsize=8)
    a.grid(alpha=0.3)
    cap = f"{paper}: {title} of {dlc} over {window}, peak at {pk:.4f} rad/s." + source_note(ds)
    return save(fig, out_dir, name, cap)


@figure("fig08_fft")
def fig08_fft(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 8: FFT amplitude spectrum of DLC1 heave with its peak."""
    ds = need_analysis(inputs, "fft_amp")
    win = window_text(ds, "freq_window")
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


@figure("fig09_singular_values")
def fig09_singular_values(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 9: singular values and cumulative energy of the snapshot matrix, both DLCs."""
    ds = need_analysis(inputs, "sv", "sv_energy")
    cut = float(analysis_settings(ds)["energy"])
    fig, ax = new_figure(1, 2, (10, 4))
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
        f"16 clean, z-scored states over {window_text(ds, 'svd_window')}; modes "
        f"needed for {cut:.0%} energy: {', '.join(notes)}." + source_note(ds)
    )
    return save(fig, out_dir, "fig09_singular_values", cap)


@figure("fig10_AB")
def fig10_AB(inputs: Inputs, out_dir: Path) -> Figure:  # noqa: N802
    """Fig. 10: heat maps of the identified A (16 x 16) and B (16 x 2)."""
    ds = need_analysis(inputs, "A", "B")
    A, B = ds["A"].values, ds["B"].values
    rows = [_short(str(n)) for n in ds["row"].values]
    cols = [_short(str(n)) for n in ds["col"].values]
    ins = [str(n) for n in ds["input"].values]
    from matplotlib.colors import SymLogNorm

    dropped = stored_attr(ds, "rom_dropped_inputs", list, [])
    ins = [f"{n}\n(dropped)" if n in dropped else n for n in ins]
    fig, ax = new_figure(1, 2, (12.5, 6.4), width_ratios=[16, 3.6])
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
    rank = analysis_settings(ds)["rank"]
    drop = ""
    if dropped:
        drop = (
            f" Inputs dropped from the fit (constant over the window, their column is zero): "
            f"{', '.join(dropped)}."
        )
    cap = (
        f"Fig. 10: state matrix A and input matrix B of the rank-{rank} DMDc identified on the "
        f"{dlc_of(ds, 0)} window {window_text(ds, 'rom_window')} (z-scored states "
        f"and inputs; diverging colour scales centred at 0; B's symmetric-log, linear within 1 % "
        f"of its largest entry, with every entry written in its cell).{drop}" + source_note(ds)
    )
    return save(fig, out_dir, "fig10_AB", cap)


def _short(name: str) -> str:
    """Compact state label for ticks (``PtfmHeave_dot`` -> ``Heave_dot``)."""
    return name[4:] if name.startswith("Ptfm") else name


@figure("fig11_rom")
def fig11_rom(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 11: constant-(A, B) free run against the truth, heave, surge and pitch."""
    ds = need_analysis(inputs, "rom_truth", "rom_pred")
    t = ds["t_rom"].values
    fig, ax = new_figure(3, 1, (9, 7), sharex=True)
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
            a.set_title(f"{nice(ch)} free-run error: {'; '.join(bits)}", fontsize=9)
        a.set_ylabel(channel_label(ch))
        a.grid(alpha=0.3)
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    rel = ""
    if "rom_rel_err" in ds:
        rel = "; RMS error relative to the channel's variation: " + ", ".join(
            f"{nice(c)} {float(ds['rom_rel_err'].sel(channel=c)):.1%}" for c in CHANNELS
        )
    cap = (
        f"Fig. 11: free run of the constant rank-{analysis_settings(ds)['rank']} DMDc "
        f"model identified on {dlc_of(ds, 0)} {window_text(ds, 'rom_window')}, from "
        f"the first snapshot of that window, against the clean truth (errors in the panel titles: "
        f"mean |error| / mean |truth|{rel})." + source_note(ds)
    )
    return save(fig, out_dir, "fig11_rom", cap)


def _forecast(inputs, out_dir, name, i, panels, paper) -> Figure:
    ds = need_analysis(inputs, "fc_truth", "fc_pred")
    dlc = dlc_of(ds, i)
    st = analysis_settings(ds)
    n_tr = int(st["forecast_train"])
    t0 = float(st["forecast_start"])
    dt = dt_of(ds)
    k = ds["fc_step"].values
    fig, ax = new_figure(len(panels), 1, (9, 2.8 * len(panels) + 0.7))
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
        a.set(xlim=(k[0], end), ylabel=channel_label(ch))
        a.set_xlabel(f"step k (Δt = {dt:g} s, k = 0 at {t0:.0f} s)")
        a.set_title(f"{dlc} {nice(ch)}: forecast steps {n_tr}-{end}", fontsize=10)
        a.grid(alpha=0.3)
    legend_top(fig, ax[0, 0])
    rank = st["forecast_rank"] or st["rank"]
    rk = f"{rank:.0%} energy" if isinstance(rank, float) and rank < 1 else f"rank {rank}"
    runs = ", ".join(f"{nice(c)} to step {e}" for c, e in panels)
    err = ds["fc_rel_err"].sel(dlc=dlc, fc_horizon=2.0)
    e2 = ", ".join(f"{nice(c)} {100 * float(err.sel(channel=c)):.0f} %" for c, _ in panels)
    cap = (
        f"{paper}: DMD (no input, {rk}) fitted on the first {n_tr} clean, z-scored snapshots of "
        f"{dlc} from {t0:.0f} s; blue: its reconstruction with optimal amplitudes, red: the "
        f"forecast from the last training snapshot ({runs}); the vertical line is the end of "
        f"the training window. The forecast starts from the last snapshot's projection onto the "
        f"{rk} modes (what an online twin knows), the reconstruction from amplitudes fitted to "
        "the whole window: the step between the two lines at the vertical line is that "
        "difference, not a jump of the forecast. RMS forecast error over the first 2 s, "
        f"relative to the training std: {e2}." + source_note(ds)
    )
    return save(fig, out_dir, name, cap)


@figure("fig12_forecast_dlc1")
def fig12_forecast_dlc1(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 12: DMD heave reconstruction and forecast of DLC1."""
    return _forecast(inputs, out_dir, "fig12_forecast_dlc1", 0, [("PtfmHeave", 1499)], "Fig. 12")


@figure("fig13_kf")
def fig13_kf(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 13: KF estimate, measurement and truth of heave, surge and pitch.

    The paper's set-up when the analysis holds it (a plain KF on the constant rank-6 (A, B) of
    DLC1 1685-1700 s, H = I, sigma = 0.5, turning points of the truth marked); else the
    windowed-DMDc KF of the results on S1 (labelled so).
    """
    if inputs.analysis is not None and "kf_est" in inputs.analysis.variables:
        return _fig13_constant_model(inputs.analysis, out_dir)
    res = need_results(inputs)
    sel = base(res)
    t, truth, est = physical_series(res, sel, "S1", ["measure", "kf"])
    fig, ax = new_figure(3, 1, (9, 7.2), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        a.plot(t, est[0, :, i], color=COLORS["measure"], lw=0.7, alpha=0.6, label="measurement")
        a.plot(t, truth[:, i], color="k", lw=1.4, label="truth")
        a.plot(t, est[1, :, i], color=COLORS["kf"], lw=1.1, label="KF estimate")
        a.set_ylabel(channel_label(ch))
        a.grid(alpha=0.3)
        rms = [np.sqrt(np.nanmean((est[k, :, i] - truth[:, i]) ** 2)) for k in (0, 1)]
        a.set_title(
            f"{nice(ch)} RMS error ({units(ch)}): measurement {rms[0]:.3g}, KF {rms[1]:.3g}",
            fontsize=9,
        )
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 13: standard Kalman filter on the windowed-DMDc prior vs the noisy measurement and "
        f"the truth, {sample_text(res, 'S1', t)}, {describe(res, sel)}; physical units."
        + source_note(res)
    )
    return save(fig, out_dir, "fig13_kf", cap)


def _fig13_constant_model(an: xr.Dataset, out_dir: Path) -> Figure:
    """Fig. 13 on the paper's set-up (the analysis' constant-model KF), turning points marked."""
    from workbench.report.tables import turning_point_errors

    t = an["t_rom"].values
    fig, ax = new_figure(3, 1, (9, 7.2), sharex=True)
    for i, ch in enumerate(CHANNELS):
        a = ax[i, 0]
        tr, m, k = (an[v].sel(channel=ch).values for v in ("kf_truth", "kf_meas", "kf_est"))
        idx, em, ek = turning_point_errors(tr, m, k)
        a.plot(t, m, color=COLORS["measure"], lw=0.7, alpha=0.6, label="measurement")
        a.plot(t, tr, color="k", lw=1.4, label="truth")
        a.plot(t, k, color=COLORS["kf"], lw=1.1, label="KF estimate")
        a.scatter(t[idx], tr[idx], s=14, color="tab:red", zorder=4, label="turning points")
        a.set_ylabel(f"{nice(ch)} (normalized)")
        a.grid(alpha=0.3)
        red = 100 * (1 - ek.mean() / em.mean()) if em.size else float("nan")
        a.set_title(
            f"{nice(ch)}: turning-point |error| measurement {em.mean():.3f}, KF {ek.mean():.3f}"
            f" ({red:.0f} % less; KF max {ek.max():.3f})",
            fontsize=9,
        )
    legend_top(fig, ax[0, 0])
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 13 (the paper's set-up): standard Kalman filter with H = I on the constant "
        f"rank-6 (A, B) of DLC1 {t[0]:.0f}-{t[-1] + DT:.0f} s, the states measured with white "
        "noise of sigma = 0.5 (normalized units), Q the model's residual covariance, "
        "R = 0.25 I; red dots: turning points of the truth, where C6 measures the peak error."
        + source_note(an)
    )
    return save(fig, out_dir, "fig13_kf", cap)


@figure("fig14_welch")
def fig14_welch(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 14: Welch PSD of DLC2 heave with its peak."""
    ds = need_analysis(inputs, "welch_psd")
    win = window_text(ds, "welch_window")
    nper = analysis_settings(ds)["welch_nperseg"]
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


@figure("fig15_dmd_dlc2")
def fig15_dmd_dlc2(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 15: DMD eigenvalues and heave-weighted amplitudes of DLC2."""
    return _dmd_figure(inputs, out_dir, 1, "fig15_dmd_dlc2", "Fig. 15")


@figure("fig16_fixed_model")
def fig16_fixed_model(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 16: one fixed (A, B) run over DLC2 against the truth, identification window shaded."""
    ds = need_analysis(inputs, "fixed_truth", "fixed_pred")
    st = analysis_settings(ds)
    t = ds["t_fixed"].values
    n_tr = int(st["forecast_train"])
    t_id = t[min(n_tr, t.size) - 1]
    split = float(st["fixed_split"])
    corr = ""
    if "fixed_corr" in ds:
        corr = "; ".join(
            f"{s}: r = {float(v):.2f}"
            for s, v in zip(ds["fixed_span"].values, ds["fixed_corr"].values, strict=True)
        )
    fig, ax = new_figure(3, 1, (9, 7.6), sharex=True)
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
            a.set_title(f"{nice(ch)}: {note}", fontsize=9)
        a.set_ylabel(channel_label(ch))
        a.grid(alpha=0.3)
    legend_top(fig, ax[0, 0])
    if corr:
        ax[0, 0].set_title(f"heave correlation with the truth - {corr}", fontsize=8)
    ax[-1, 0].set(xlabel="time (s)", xlim=(t[0], t[-1]))
    cap = (
        f"Fig. 16: one rank-{st['rank']} DMDc model identified on the first {n_tr} "
        f"snapshots of {dlc_of(ds, 1)} from {t[0]:.0f} s (shaded) and run with the measured inputs "
        f"to {t[-1]:.0f} s (dotted line: {split:.0f} s); heave correlation per span: {corr}."
        + source_note(ds)
    )
    return save(fig, out_dir, "fig16_fixed_model", cap)


@figure("fig17_forecast_dlc2")
def fig17_forecast_dlc2(inputs: Inputs, out_dir: Path) -> Figure:
    """Fig. 17: DMD forecasts of DLC2 heave (to step 850) and surge (to step 1000)."""
    return _forecast(
        inputs,
        out_dir,
        "fig17_forecast_dlc2",
        1,
        [("PtfmHeave", 850), ("PtfmSurge", 1000)],
        "Fig. 17",
    )
