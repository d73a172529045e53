"""The paper's single-window analyses, one function per figure or table group.

Each function takes the records by DLC (or the ROM fit of :func:`rom_fit`) and the
:class:`~workbench.analysis.config.AnalysisConfig`, and returns its coordinates and its
variables as ``name -> (dims, values, units, long_name)``;
:func:`workbench.analysis.paper.paper_analysis` puts them into one dataset.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass

import numpy as np
import xarray as xr

from workbench.analysis.config import AnalysisConfig
from workbench.analysis.numerics import (
    constant_model_kf,
    corr,
    dmd_forecast,
    fft_amplitude,
    rel_rms,
    span,
    zscore,
    zscored_inputs,
)
from workbench.data.schema import DISPLACEMENTS, DT, INPUTS, STATES, state_matrix
from workbench.models.dmd import fit_dmd
from workbench.models.dmdc import DMDcModel, fit_dmdc
from workbench.models.frequency import refine_peak, welch
from workbench.models.linear import predict

#: Variables of a figure group: name -> (dims, values, units, long_name).
Variables = dict[str, tuple]
#: Coordinates of a figure group: name -> values.
Coords = dict[str, object]

_HEAVE = STATES.index("PtfmHeave")
#: Columns of the 16 states that are the 8 displacement channels.
_DISP_IDX = [STATES.index(c) for c in DISPLACEMENTS]


def fig5_wind(recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig) -> tuple[Coords, Variables]:
    """Fig. 5: hub-height wind of the stochastic record (4 Hz) and the mean shear profile.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings.

    Returns
    -------
    (dict, dict)
        Coordinates ``t_wind``, ``height``; variables ``wind_hub``, ``shear_speed`` (each
        ``(dims, values, units, long_name)``).
    """
    r2 = recs[cfg.stochastic]
    coords: Coords = {"t_wind": r2["time"].values[::10]}
    out: Variables = {
        "wind_hub": (
            ("t_wind",),
            r2["Wind1VelX"].values[::10],
            "m/s",
            f"hub-height wind speed, {cfg.stochastic}",
        )
    }
    shear = float(r2.attrs.get("shear_exponent", 0.12))
    hub = float(r2.attrs.get("hub_height", 150.0))
    heights = np.linspace(10.0, 270.0, 53)
    coords["height"] = heights
    out["shear_speed"] = (
        ("height",),
        float(np.mean(r2["Wind1VelX"].values)) * (heights / hub) ** shear,
        "m/s",
        f"mean wind speed profile U_hub (z / {hub:.0f} m)^{shear}",
    )
    return coords, out


def fig6_table2_responses(
    recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig
) -> tuple[Coords, Variables]:
    """Fig. 6 and Table 2: the displacement responses and their statistics, physical units.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``response_window``).

    Returns
    -------
    (dict, dict)
        Coordinates ``t_resp``, ``span``; variables ``response`` (over the response window),
        ``stat_mean``, ``stat_std`` (over 0-1800 s and 200-1800 s).
    """
    disp = list(DISPLACEMENTS)
    resp, means, stds = [], [], []
    for d in cfg.dlcs:
        win = span(recs[d], *cfg.response_window)
        resp.append(np.column_stack([win[c].values for c in disp]))
        rows_m, rows_s = [], []
        for lo in (0.0, 200.0):
            part = span(recs[d], lo, 1800.0 + DT)
            v = np.column_stack([part[c].values for c in disp])
            rows_m.append(v.mean(axis=0))
            rows_s.append(v.std(axis=0))
        means.append(rows_m)
        stds.append(rows_s)
    coords: Coords = {
        "t_resp": span(recs[cfg.regular], *cfg.response_window)["time"].values,
        "span": ["0-1800 s", "200-1800 s"],
    }
    dims = ("dlc", "span", "channel")
    out: Variables = {
        "response": (("dlc", "t_resp", "channel"), np.array(resp), "", "platform response"),
        "stat_mean": (dims, np.array(means), "", "mean of the response"),
        "stat_std": (dims, np.array(stds), "", "standard deviation of the response"),
    }
    return coords, out


def _heave_dmd(win: xr.Dataset) -> tuple[np.ndarray, ...]:
    """Full-rank DMD of a window's z-scored clean states, modes sorted by heave weight.

    Returns Re and Im of the eigenvalues, Im s = Im ln(lambda) / dt, the heave weights
    |b_i| |Phi_heave,i| (each padded with NaN to 16 modes) and the dominant heave frequency
    (the first oscillating mode; NaN without one).
    """
    z, _, _ = zscore(state_matrix(win, "truth"))
    res = fit_dmd(z, DT, rank=min(z.shape[0], z.shape[1] - 1))
    lam = np.asarray(res.eigs)
    s = np.log(lam.astype(complex)) / DT
    weights = np.abs(res.amplitudes) * np.abs(res.modes[_HEAVE])
    order = np.argsort(-weights)
    pad = len(STATES) - lam.size
    padded = [
        np.pad(v, (0, pad), constant_values=np.nan)
        for v in (lam.real[order], lam.imag[order], s.imag[order], weights[order])
    ]
    osc = s.imag[order] > 0
    freq = float(s.imag[order][osc][0]) if osc.any() else np.nan
    return (*padded, freq)


def frequency_identification(
    recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig
) -> tuple[Coords, Variables]:
    """Figs. 7, 8, 14, 15 (C2-C4): the heave frequency by DMD, FFT and Welch.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``freq_window``, ``welch_window``, ``welch_nperseg``).

    Returns
    -------
    (dict, dict)
        Coordinates ``mode``, ``f_fft``, ``f_welch`` (rad/s, up to 3 rad/s); variables
        ``dmd_eig_re``, ``dmd_eig_im``, ``dmd_omega``, ``dmd_amp_heave``, ``dmd_freq_heave``
        (full-rank DMD, the regular DLC over the frequency window, the stochastic one over the
        Welch window), ``fft_amp``, ``fft_peak`` (frequency window), ``welch_psd``,
        ``welch_peak`` (Welch window).
    """
    dmd, fft_amp, fft_pk, psd, w_pk = [], [], [], [], []
    for d in cfg.dlcs:
        win = span(recs[d], *cfg.freq_window)
        dmd.append(_heave_dmd(win if d == cfg.regular else span(recs[d], *cfg.welch_window)))
        w_fft, a_fft = fft_amplitude(win["PtfmHeave"].values, DT)
        fft_amp.append(a_fft)
        fft_pk.append(2 * np.pi * refine_peak(w_fft / (2 * np.pi), a_fft**2))
        wwin = span(recs[d], *cfg.welch_window)["PtfmHeave"].values
        nper = min(cfg.welch_nperseg, wwin.size)
        f_w, p_w = welch(wwin, fs=1 / DT, nperseg=nper, nfft=8 * nper)
        psd.append(p_w)
        w_pk.append(2 * np.pi * refine_peak(f_w, p_w))
    eig_re, eig_im, omega, amp_h, f_dmd = (np.array(v) for v in zip(*dmd, strict=True))
    keep_fft = w_fft <= 3.0
    keep_w = 2 * np.pi * f_w <= 3.0
    coords: Coords = {
        "mode": np.arange(len(STATES)),
        "f_fft": w_fft[keep_fft],
        "f_welch": 2 * np.pi * f_w[keep_w],
    }
    fw = f"{cfg.freq_window[0]:.0f}-{cfg.freq_window[1]:.0f} s"
    ww = f"{cfg.welch_window[0]:.0f}-{cfg.welch_window[1]:.0f} s"
    dm = ("dlc", "mode")
    out: Variables = {
        "dmd_eig_re": (dm, eig_re, "1", f"Re lambda, full-rank DMD {fw}"),
        "dmd_eig_im": (dm, eig_im, "1", f"Im lambda, full-rank DMD {fw}"),
        "dmd_omega": (dm, omega, "rad/s", "Im s = Im ln(lambda) / dt"),
        "dmd_amp_heave": (
            dm,
            amp_h,
            "1",
            "heave-weighted mode amplitude |b_i| |Phi_heave,i| (modes sorted by it)",
        ),
        "dmd_freq_heave": (("dlc",), f_dmd, "rad/s", f"DMD dominant heave, {fw}"),
        "fft_amp": (
            ("dlc", "f_fft"),
            np.array(fft_amp)[:, keep_fft],
            "m",
            f"FFT amplitude of heave, {fw} (Hann, zero-padded x16)",
        ),
        "fft_peak": (("dlc",), np.array(fft_pk), "rad/s", f"FFT peak of heave, {fw}"),
        "welch_psd": (
            ("dlc", "f_welch"),
            np.array(psd)[:, keep_w] / (2 * np.pi),
            "m2 s/rad",
            f"Welch PSD of heave, {ww} (nperseg {cfg.welch_nperseg})",
        ),
        "welch_peak": (("dlc",), np.array(w_pk), "rad/s", f"Welch peak of heave, {ww}"),
    }
    return coords, out


def fig9_singular_values(
    recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig
) -> tuple[Coords, Variables]:
    """Fig. 9 (C1): singular values and cumulative energy of the 16 clean states.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``svd_window``).

    Returns
    -------
    (dict, dict)
        Coordinate ``sv_index``; variables ``sv``, ``sv_energy`` of the snapshot matrix X
        over the SVD window.
    """
    svs, ens = [], []
    for d in cfg.dlcs:
        z, _, _ = zscore(state_matrix(span(recs[d], *cfg.svd_window), "truth"))
        sig = np.linalg.svd(z[:, :-1], compute_uv=False)
        svs.append(sig)
        ens.append(np.cumsum(sig**2) / np.sum(sig**2))
    sw = f"{cfg.svd_window[0]:.0f}-{cfg.svd_window[1]:.0f} s"
    coords: Coords = {"sv_index": np.arange(1, len(STATES) + 1)}
    out: Variables = {
        "sv": (("dlc", "sv_index"), np.array(svs), "1", f"singular values of X, {sw}"),
        "sv_energy": (("dlc", "sv_index"), np.array(ens), "1", "cumulative energy fraction"),
    }
    return coords, out


@dataclass(frozen=True)
class RomFit:
    """The constant rank-r DMDc of the regular record's ROM window (Figs. 10, 11, 13; C5, C6).

    Parameters
    ----------
    time : numpy.ndarray
        (T,) times of the window, s.
    x_phys : numpy.ndarray
        (T, 16) clean states, physical units.
    z : numpy.ndarray
        (16, T) the states z-scored by the window's ``mean`` and ``std``.
    mean, std : numpy.ndarray
        (16,) the z-score.
    u : numpy.ndarray
        (2, T) z-scored inputs.
    model : DMDcModel
        The rank-r model identified on the whole window.
    """

    time: np.ndarray
    x_phys: np.ndarray
    z: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    u: np.ndarray
    model: DMDcModel


def rom_fit(recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig) -> RomFit:
    """Identify the constant rank-r (A, B) on the regular record's ROM window (C5).

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``regular``, ``rom_window``, ``rank``).

    Returns
    -------
    RomFit
    """
    win = span(recs[cfg.regular], *cfg.rom_window)
    x_phys = state_matrix(win, "truth")
    z, mean, std = zscore(x_phys)
    u = zscored_inputs(win)
    model = fit_dmdc(z, u[:, :-1], rank=cfg.rank, dt=DT)
    return RomFit(win["time"].values, x_phys, z, mean, std, u, model)


def fig10_11_rom(fit: RomFit, cfg: AnalysisConfig) -> tuple[Coords, Variables]:
    """Figs. 10, 11 (C5): the identified (A, B) and its free run from the window's start.

    Parameters
    ----------
    fit : RomFit
        From :func:`rom_fit`.
    cfg : AnalysisConfig
        Windows and settings (``rank``, for the labels).

    Returns
    -------
    (dict, dict)
        Coordinates ``col``, ``input``, ``t_rom``; variables ``A``, ``B`` (normalized),
        ``rom_truth``, ``rom_pred``, ``rom_rel_err`` (relative to the channel's variation),
        ``rom_rel_err_value`` (relative to its value).
    """
    model, idx = fit.model, _DISP_IDX
    run = predict(model, fit.z[:, 0], fit.u[:, :-1])
    pred = run.T * fit.std + fit.mean
    truth = fit.x_phys[:, idx]
    coords: Coords = {"col": list(STATES), "input": list(INPUTS), "t_rom": fit.time}
    err = np.abs(pred[:, idx] - truth).mean(axis=0)
    out: Variables = {
        "A": (("row", "col"), model.A, "1", f"identified A (rank {cfg.rank}, normalized)"),
        "B": (("row", "input"), model.B, "1", f"identified B (rank {cfg.rank}, normalized)"),
        "rom_truth": (("t_rom", "channel"), truth, "", "true response"),
        "rom_pred": (("t_rom", "channel"), pred[:, idx], "", "constant-(A, B) free run"),
        "rom_rel_err": (
            ("channel",),
            rel_rms(pred[:, idx], truth),
            "1",
            "RMS(error) / RMS(truth - mean) of the free run",
        ),
        "rom_rel_err_value": (
            ("channel",),
            err / np.abs(truth).mean(axis=0),
            "1",
            "mean |error| / mean |truth| of the free run (relative to the value)",
        ),
    }
    return coords, out


def fig13_constant_kf(fit: RomFit, cfg: AnalysisConfig) -> tuple[Coords, Variables]:
    """Fig. 13 (C6): the plain KF on the constant model of :func:`rom_fit`, H = I, sigma = 0.5.

    Parameters
    ----------
    fit : RomFit
        From :func:`rom_fit`.
    cfg : AnalysisConfig
        Windows and settings (``kf_seed``).

    Returns
    -------
    (dict, dict)
        No coordinates; variables ``kf_truth``, ``kf_meas``, ``kf_est`` (normalized units).
    """
    kf_truth, kf_meas, kf_est = constant_model_kf(fit.model, fit.z, fit.u, cfg.kf_seed)
    out: Variables = {}
    for name, v in (("kf_truth", kf_truth), ("kf_meas", kf_meas), ("kf_est", kf_est)):
        out[name] = (
            ("t_rom", "channel"),
            v[:, _DISP_IDX],
            "1",
            f"{name[3:]}, normalized (Fig. 13)",
        )
    return {}, out


def fig12_17_forecasts(
    recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig
) -> tuple[Coords, Variables]:
    """Figs. 12, 17 (C8): rank-r DMD of the first training snapshots, then a forecast.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``forecast_start``, ``forecast_train``, ``forecast_steps``,
        ``forecast_rank``, ``rank``).

    Returns
    -------
    (dict, dict)
        Coordinates ``fc_step``, ``fc_horizon`` (1, 2, 5, 10 s); variables ``fc_truth``,
        ``fc_pred`` (reconstruction over the training snapshots, forecast from the last),
        ``fc_rel_err`` (RMS error over each horizon / std of the truth over training).
    """
    n_tr, n_pr, idx = cfg.forecast_train, cfg.forecast_steps, _DISP_IDX
    horizons = np.array([1.0, 2.0, 5.0, 10.0])
    fc_t, fc_p, fc_e = [], [], []
    for d in cfg.dlcs:
        t0 = cfg.forecast_start
        win = span(recs[d], t0, t0 + (n_tr + n_pr) * DT)
        x_phys = state_matrix(win, "truth")
        z, mean, std = zscore(x_phys[:n_tr])
        res = fit_dmd(z, DT, rank=cfg.forecast_rank or cfg.rank)
        pred = dmd_forecast(res.modes, res.eigs, z, n_pr).T * std + mean
        fc_t.append(x_phys[:, idx])
        fc_p.append(pred[:, idx])
        scale = x_phys[:n_tr, idx].std(axis=0)
        errs = []
        for h in horizons:
            k = n_tr + int(round(h / DT))
            rms = np.sqrt(np.mean((pred[n_tr:k, idx] - x_phys[n_tr:k, idx]) ** 2, axis=0))
            errs.append(rms / np.where(scale > 0, scale, np.nan))
        fc_e.append(errs)
    coords: Coords = {"fc_step": np.arange(n_tr + n_pr), "fc_horizon": horizons}
    dims = ("dlc", "fc_step", "channel")
    out: Variables = {
        "fc_truth": (dims, np.array(fc_t), "", "true response"),
        "fc_pred": (
            dims,
            np.array(fc_p),
            "",
            f"DMD reconstruction (steps < {n_tr}, optimal amplitudes) and forecast from the "
            "last training snapshot",
        ),
        "fc_rel_err": (
            ("dlc", "fc_horizon", "channel"),
            np.array(fc_e),
            "1",
            "RMS forecast error over the horizon / std of the truth over the training window",
        ),
    }
    return coords, out


def fig16_fixed_model(
    recs: Mapping[str, xr.Dataset], cfg: AnalysisConfig
) -> tuple[Coords, Variables]:
    """Fig. 16 (C7): one (A, B) identified on the stochastic record, run on without refresh.

    Parameters
    ----------
    recs : mapping of str to xarray.Dataset
        The records by DLC.
    cfg : AnalysisConfig
        Windows and settings (``fixed_start``, ``fixed_end``, ``fixed_split``,
        ``forecast_train`` identification steps, ``rank``).

    Returns
    -------
    (dict, dict)
        Coordinates ``t_fixed``, ``fixed_span``; variables ``fixed_truth``, ``fixed_pred``,
        ``fixed_corr`` (heave correlation over the identification window, up to the split
        and after it).
    """
    n_tr, idx = cfg.forecast_train, _DISP_IDX
    win = span(recs[cfg.stochastic], cfg.fixed_start, cfg.fixed_end)
    x_phys = state_matrix(win, "truth")
    z_id, mean, std = zscore(x_phys[:n_tr])
    u_all = np.column_stack([win[n].values for n in INPUTS])
    um, us = u_all[:n_tr].mean(axis=0), u_all[:n_tr].std(axis=0)
    us = np.where(us > 1e-12, us, 1.0)
    u_all = ((u_all - um) / us).T
    fixed = fit_dmdc(z_id, u_all[:, : n_tr - 1], rank=cfg.rank, dt=DT)
    run = predict(fixed, z_id[:, 0], u_all[:, :-1]).T * std + mean
    t = win["time"].values
    hv = idx[list(DISPLACEMENTS).index("PtfmHeave")]
    ident_end = t[n_tr - 1]
    spans = [
        (t <= ident_end),
        (t > ident_end) & (t <= cfg.fixed_split),
        (t > cfg.fixed_split),
    ]
    coords: Coords = {
        "t_fixed": t,
        "fixed_span": [
            f"{t[0]:.0f}-{ident_end:.0f} s (identification)",
            f"{ident_end:.0f}-{cfg.fixed_split:.0f} s",
            f"{cfg.fixed_split:.0f}-{t[-1]:.0f} s",
        ],
    }
    out: Variables = {
        "fixed_truth": (("t_fixed", "channel"), x_phys[:, idx], "", "true response"),
        "fixed_pred": (("t_fixed", "channel"), run[:, idx], "", "fixed-(A, B) free run"),
        "fixed_corr": (
            ("fixed_span",),
            np.array([corr(run[m, hv], x_phys[m, hv]) for m in spans]),
            "1",
            "correlation of the fixed-model heave with the true heave",
        ),
    }
    return coords, out


def natural_periods(source) -> tuple[Coords, Variables]:
    """Natural periods and damping of the built-in simulator against their targets.

    Parameters
    ----------
    source : BuiltinSource or OpenFASTSource or None
        The data source; other than the built-in simulator (None is it), the periods and
        targets are NaN.

    Returns
    -------
    (dict, dict)
        Coordinate ``dof``; variables ``natural_period``, ``natural_target_lo``,
        ``natural_target_hi``, ``natural_damping``.
    """
    from workbench.data.simulate import SimulatorParams
    from workbench.data.simulate.params import NATURAL_PERIOD_TARGETS
    from workbench.data.sources import BuiltinSource, simulator_model

    dofs = list(NATURAL_PERIOD_TARGETS)
    nan = np.full(len(dofs), np.nan)
    if source is not None and not isinstance(source, BuiltinSource):
        per, lo, hi, zeta = nan, nan.copy(), nan.copy(), nan.copy()
    else:
        params = getattr(source, "params", None) or SimulatorParams()
        modes = {m["dof"]: m for m in simulator_model(params).natural_modes()}
        per = np.array([modes[d]["period"] if d in modes else np.nan for d in dofs])
        zeta = np.array([modes[d]["damping_ratio"] if d in modes else np.nan for d in dofs])
        lo = np.array([NATURAL_PERIOD_TARGETS[d][0] for d in dofs], float)
        hi = np.array([NATURAL_PERIOD_TARGETS[d][1] for d in dofs], float)
    out: Variables = {
        "natural_period": (("dof",), per, "s", "natural period (parked linear system)"),
        "natural_target_lo": (("dof",), lo, "s", "target range, low"),
        "natural_target_hi": (("dof",), hi, "s", "target range, high"),
        "natural_damping": (("dof",), zeta, "1", "damping ratio"),
    }
    return {"dof": dofs}, out
