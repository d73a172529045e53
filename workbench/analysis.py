"""The paper's single-window analyses (Figures 5-12 and 14-17, Table 2, claims C1-C8), stored.

The report (:mod:`workbench.report`) draws every figure from stored netCDF results and never
simulates or identifies anything itself. The filter results come from the estimation jobs of a
sweep; this module computes the rest — the analyses the paper illustrates on one window of the
DLC1 (regular wave, steady wind) and DLC2 (irregular wave, turbulent wind) records — as one
self-describing :class:`xarray.Dataset`. ``python -m workbench +point=figures`` (part of
``+sweep=paper``) runs it as a job; the sweep's collector writes it as ``analysis.nc`` beside
``results.nc``.

Protocol (recorded in the attributes): the single-window identifications of Figures 7-12 and
15-17 use the *clean* simulated states, each window z-scored by its own mean and standard
deviation (the paper's apparent protocol for these illustrations; the estimation jobs use the
noisy measurements). Windows are the paper's where it states them (C1: DLC1 1685-1700 s; Fig. 8:
1600-1700 s; Fig. 14: Welch over 200-1800 s; Figs. 12, 17: 600 training steps); where it does
not, the choice is an :class:`AnalysisConfig` default and is written into the dataset.

Contents (dimension ``dlc`` = DLC1, DLC2 where both are analysed):

* ``wind_hub(t_wind)`` DLC2 hub-height wind over the record, 4 Hz; ``shear_speed(height)`` the
  power-law mean profile (Fig. 5).
* ``response(dlc, t_resp, channel)`` the eight displacement channels over 1650-1750 s (Fig. 6).
* ``stat_mean``/``stat_std(dlc, span, channel)`` over 0-1800 s and 200-1800 s (Table 2).
* ``dmd_eig_re``/``dmd_eig_im``/``dmd_omega``/``dmd_amp_heave(dlc, mode)``, full-rank DMD of
  the 16 states (DLC1: over the frequency window; DLC2: over the Welch window, as C3 compares
  them); ``dmd_freq_heave(dlc)`` its dominant heave frequency (Figs. 7, 15; C2-C4).
* ``fft_amp(dlc, f_fft)`` and ``fft_peak(dlc)`` (Fig. 8); ``welch_psd(dlc, f_welch)`` and
  ``welch_peak(dlc)`` (Fig. 14).
* ``sv(dlc, sv_index)`` and ``sv_energy(dlc, sv_index)`` over the SVD window (Fig. 9; C1).
* ``A(row, col)``, ``B(row, input)`` of the rank-r DMDc of DLC1 over the ROM window (Fig. 10).
* ``rom_truth``/``rom_pred(t_rom, channel)``, ``rom_rel_err(channel)`` (error relative to the
  channel's variation) and ``rom_rel_err_value(channel)`` (relative to its value) (Fig. 11; C5).
* ``kf_meas``/``kf_est(t_rom, channel)``: the paper's Fig. 13 / C6 set-up, a plain KF on that
  constant (A, B) with H = I over the same window, the states measured with white noise of
  sigma = 0.5 (normalized units; noise seed ``kf_seed``), Q the fit's residual covariance,
  R = 0.25 I; normalized units like ``rom_*`` divided by their std (``kf_truth``).
* ``fc_truth``/``fc_pred(dlc, fc_step, channel)``: rank-r DMD of the first 600 snapshots,
  reconstructed over them and forecast from the last; ``fc_rel_err(dlc, fc_horizon, channel)``
  (Figs. 12, 17; C8).
* ``fixed_truth``/``fixed_pred(t_fixed, channel)``, ``fixed_corr(fixed_span)`` (Fig. 16; C7).
* ``natural_period``/``natural_target_lo``/``natural_target_hi``/``natural_damping(dof)``
  (built-in simulator only; NaN for OpenFAST records).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.data import load_record
from workbench.data.schema import DISPLACEMENTS, DT, INPUTS, STATES, state_matrix, units
from workbench.errors import ConfigError
from workbench.models.dmd import fit_dmd
from workbench.models.dmdc import fit_dmdc, predict
from workbench.models.frequency import refine_peak, welch

#: Attribute that tells a stored analysis from an estimation result.
KIND = "paper_analysis"


@dataclass(frozen=True)
class AnalysisConfig:
    """Windows and settings of the single-window analyses (seconds of the 1800 s records).

    Attributes
    ----------
    regular, stochastic : str
        The DLC of the regular-wave/steady-wind and of the stochastic analyses.
    rank : int
        DMDc rank of the constant (A, B) models (Figs. 10, 11, 16).
    energy : float
        Singular-value energy cut (Fig. 9; C1).
    svd_window, rom_window : tuple of float
        C1's and C5's window (DLC1 1685-1700 s).
    freq_window : tuple of float
        DMD and FFT window of the frequency identification (Figs. 7, 8, 15).
    welch_window : tuple of float
        Welch window (Fig. 14: 200-1800 s).
    welch_nperseg : int
        Samples per Welch segment.
    response_window : tuple of float
        Fig. 6's window.
    forecast_start : float
        First sample of the forecast training windows (Figs. 12, 17).
    forecast_train, forecast_steps : int
        Training snapshots (600) and predicted steps after them (900).
    forecast_rank : int or float, optional
        DMD truncation of the forecasts (integer rank or energy fraction; default ``rank``,
        the paper's 6).
    fixed_start : float
        Start of the fixed-(A, B) identification window (Fig. 16), identified on
        ``forecast_train`` steps and run to ``fixed_end``.
    fixed_end : float
        End of the fixed-(A, B) simulation.
    fixed_split : float
        Time after which the paper reports the fixed model failing (C7: 1640 s).
    kf_seed : int
        Noise seed of the measurements of the constant-model KF (Fig. 13; C6).
    """

    regular: str = "DLC1"
    stochastic: str = "DLC2"
    rank: int = 6
    energy: float = 0.95
    svd_window: tuple[float, float] = (1685.0, 1700.0)
    rom_window: tuple[float, float] = (1685.0, 1700.0)
    freq_window: tuple[float, float] = (1600.0, 1700.0)
    welch_window: tuple[float, float] = (200.0, 1800.0)
    welch_nperseg: int = 16000
    response_window: tuple[float, float] = (1650.0, 1750.0)
    forecast_start: float = 1685.0
    forecast_train: int = 600
    forecast_steps: int = 900
    forecast_rank: float | None = None
    fixed_start: float = 1600.0
    fixed_end: float = 1700.0
    fixed_split: float = 1640.0
    kf_seed: int = 1685

    def __post_init__(self) -> None:
        if not (isinstance(self.rank, int) and 1 <= self.rank <= len(STATES)):
            raise ConfigError(f"analysis rank must be an integer in 1..16, got {self.rank!r}.")
        if not 0 < self.energy < 1:
            raise ConfigError(f"analysis energy must be in (0, 1), got {self.energy!r}.")
        for name in ("svd_window", "rom_window", "freq_window", "welch_window", "response_window"):
            lo, hi = getattr(self, name)
            if not 0 <= lo < hi:
                raise ConfigError(f"analysis {name} must be (start, end) with start < end.")


def _span(rec: xr.Dataset, lo: float, hi: float) -> xr.Dataset:
    t = rec["time"].values
    keep = (t >= lo - 1e-9) & (t < hi - 1e-9)
    if keep.sum() < 10:
        raise ConfigError(
            f"the {rec.attrs.get('dlc', '')} record ({t[0]:.0f}-{t[-1]:.0f} s) does not cover "
            f"{lo:.0f}-{hi:.0f} s."
        )
    return rec.isel(time=np.nonzero(keep)[0])


def _zscore(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(T, n) -> z (n, T), mean, std (constant channels get std 1)."""
    mean, std = x.mean(axis=0), x.std(axis=0)
    std = np.where(std > 1e-12 * np.maximum(1.0, np.abs(mean)), std, 1.0)
    return ((x - mean) / std).T, mean, std


def _inputs(win: xr.Dataset) -> np.ndarray:
    u = np.column_stack([win[n].values for n in INPUTS])
    return _zscore(u)[0]


def _fft(signal: np.ndarray, dt: float, pad: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of a Hann-windowed, zero-padded, mean-removed signal."""
    x = np.asarray(signal, float)
    w = np.hanning(x.size)
    nfft = pad * x.size
    amp = 2 * np.abs(np.fft.rfft((x - x.mean()) * w, nfft)) / w.sum()
    return 2 * np.pi * np.fft.rfftfreq(nfft, dt), amp


def _rel_rms(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """RMS(pred - truth) / RMS(truth - mean(truth)) per column (relative error)."""
    den = np.sqrt(np.mean((truth - truth.mean(axis=0)) ** 2, axis=0))
    return np.sqrt(np.mean((pred - truth) ** 2, axis=0)) / np.where(den > 0, den, np.nan)


def _dmd_forecast(phi: np.ndarray, lam: np.ndarray, z: np.ndarray, steps: int) -> np.ndarray:
    """DMD reconstruction of the training snapshots and forecast from the last of them.

    Parameters
    ----------
    phi : numpy.ndarray
        (n, r) DMD modes.
    lam : numpy.ndarray
        (r,) eigenvalues.
    z : numpy.ndarray
        (n, N) training snapshots.
    steps : int
        Steps forecast after the last training snapshot.

    Returns
    -------
    numpy.ndarray
        (n, N + steps): columns < N the reconstruction with optimal amplitudes (least squares
        over all N snapshots, Jovanovic et al. 2014), columns >= N the forecast
        x_(N-1+k) = Re Phi Lambda^k Phi^+ x_(N-1) from the last training snapshot (what a
        digital twin can do online).
    """
    n_tr = z.shape[1]
    vand = lam[:, None] ** np.arange(n_tr)[None]
    p = (phi.conj().T @ phi) * np.conj(vand @ vand.conj().T)
    q = np.conj(np.diag(vand @ z.conj().T @ phi))
    b = np.linalg.lstsq(p, q, rcond=None)[0]
    recon = np.real(phi @ (b[:, None] * vand))
    b_last = np.linalg.lstsq(phi, z[:, -1].astype(complex), rcond=None)[0]
    k = np.arange(1, steps + 1)
    fc = np.real(phi @ (b_last[:, None] * lam[:, None] ** k[None]))
    return np.hstack([recon, fc])


def _corr(a: np.ndarray, b: np.ndarray) -> float:
    a, b = a - a.mean(), b - b.mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / den) if den > 0 else float("nan")


def _constant_model_kf(model, z: np.ndarray, u: np.ndarray, seed: int):
    """The paper's Fig. 13 KF: constant (A, B), H = I, measurements z + 0.5 N(0, 1).

    Parameters
    ----------
    model : DMDcModel
        The constant rank-r model of the window (normalized units).
    z : numpy.ndarray
        (n, T) normalized true states of the window.
    u : numpy.ndarray
        (m, T) inputs.
    seed : int
        Noise seed.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray, numpy.ndarray)
        (T, n) truth, measurement and KF posterior, normalized units. Q is the covariance of
        the model's one-step residuals on the window, R = 0.25 I, x_0 = y_0, P_0 = R.
    """
    from workbench.filters import PRESETS, AdaptiveKalmanFilter

    n, t_len = z.shape
    y = z + 0.5 * np.random.default_rng(seed).standard_normal(z.shape)
    resid = z[:, 1:] - model.A @ z[:, :-1] - model.B @ u[:, :-1]
    r = 0.25 * np.eye(n)
    kf = AdaptiveKalmanFilter(
        model.A, model.B, np.eye(n), PRESETS["kf"], x0=y[:, 0], P0=r, Q0=np.cov(resid), R0=r
    )
    est = np.empty((t_len, n))
    est[0] = y[:, 0]
    for k in range(1, t_len):
        kf.predict(u[:, k - 1])
        kf.update(y[:, k])
        est[k] = kf.x
    return z.T, y.T, est


def paper_analysis(config: AnalysisConfig | None = None, source=None) -> xr.Dataset:
    """Compute the single-window analyses of the paper (module docstring) from the records.

    Parameters
    ----------
    config : AnalysisConfig, optional
        Windows and settings (default: the paper's).
    source : BuiltinSource or OpenFASTSource, optional
        Where the DLC1/DLC2 records come from (default: the built-in simulator).

    Returns
    -------
    xarray.Dataset
        The variables listed in the module docstring, with CF ``units``/``long_name``, the
        settings in the attributes and ``result_kind = "paper_analysis"``.

    Raises
    ------
    ConfigError
        A window the records do not cover, or bad settings.
    """
    cfg = config or AnalysisConfig()
    dlcs = [cfg.regular, cfg.stochastic]
    recs = {d: load_record(d, source) for d in dlcs}
    heave = STATES.index("PtfmHeave")
    disp = list(DISPLACEMENTS)
    out: dict[str, tuple] = {}
    coords: dict[str, object] = {"dlc": dlcs, "channel": disp, "row": list(STATES)}

    # Fig. 5: hub-height wind of the stochastic record (4 Hz) and the mean shear profile
    r2 = recs[cfg.stochastic]
    wind = r2["Wind1VelX"].values[::10]
    coords["t_wind"] = r2["time"].values[::10]
    out["wind_hub"] = (("t_wind",), wind, "m/s", f"hub-height wind speed, {cfg.stochastic}")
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

    # Fig. 6 and Table 2: responses and statistics in physical units
    resp, means, stds = [], [], []
    for d in dlcs:
        win = _span(recs[d], *cfg.response_window)
        resp.append(np.column_stack([win[c].values for c in disp]))
        rows_m, rows_s = [], []
        for lo in (0.0, 200.0):
            part = _span(recs[d], lo, 1800.0 + DT)
            v = np.column_stack([part[c].values for c in disp])
            rows_m.append(v.mean(axis=0))
            rows_s.append(v.std(axis=0))
        means.append(rows_m)
        stds.append(rows_s)
    coords["t_resp"] = _span(recs[cfg.regular], *cfg.response_window)["time"].values
    coords["span"] = ["0-1800 s", "200-1800 s"]
    out["response"] = (("dlc", "t_resp", "channel"), np.array(resp), "", "platform response")
    out["stat_mean"] = (("dlc", "span", "channel"), np.array(means), "", "mean of the response")
    out["stat_std"] = (
        ("dlc", "span", "channel"),
        np.array(stds),
        "",
        "standard deviation of the response",
    )

    # Figs. 7, 8, 14, 15: frequency identification of heave (DMD, FFT, Welch)
    eig_re, eig_im, omega, amp_h, f_dmd, fft_amp, fft_pk, psd, w_pk = ([] for _ in range(9))
    for d in dlcs:
        win = _span(recs[d], *cfg.freq_window)
        dmd_win = win if d == cfg.regular else _span(recs[d], *cfg.welch_window)
        z, _, _ = _zscore(state_matrix(dmd_win, "truth"))
        res = fit_dmd(z, DT, rank=min(z.shape[0], z.shape[1] - 1))
        lam = np.asarray(res.eigs)
        s = np.log(lam.astype(complex)) / DT
        weights = np.abs(res.amplitudes) * np.abs(res.modes[heave])
        order = np.argsort(-weights)
        pad = len(STATES) - lam.size
        eig_re.append(np.pad(lam.real[order], (0, pad), constant_values=np.nan))
        eig_im.append(np.pad(lam.imag[order], (0, pad), constant_values=np.nan))
        omega.append(np.pad(s.imag[order], (0, pad), constant_values=np.nan))
        amp_h.append(np.pad(weights[order], (0, pad), constant_values=np.nan))
        osc = s.imag[order] > 0
        f_dmd.append(float(s.imag[order][osc][0]) if osc.any() else np.nan)
        hv = win["PtfmHeave"].values
        w_fft, a_fft = _fft(hv, DT)
        fft_amp.append(a_fft)
        fft_pk.append(2 * np.pi * refine_peak(w_fft / (2 * np.pi), a_fft**2))
        wwin = _span(recs[d], *cfg.welch_window)["PtfmHeave"].values
        nper = min(cfg.welch_nperseg, wwin.size)
        f_w, p_w = welch(wwin, fs=1 / DT, nperseg=nper, nfft=8 * nper)
        psd.append(p_w)
        w_pk.append(2 * np.pi * refine_peak(f_w, p_w))
    keep_fft = w_fft <= 3.0
    keep_w = 2 * np.pi * f_w <= 3.0
    coords["mode"] = np.arange(len(STATES))
    coords["f_fft"] = w_fft[keep_fft]
    coords["f_welch"] = 2 * np.pi * f_w[keep_w]
    fw = f"{cfg.freq_window[0]:.0f}-{cfg.freq_window[1]:.0f} s"
    out["dmd_eig_re"] = (("dlc", "mode"), np.array(eig_re), "1", f"Re lambda, full-rank DMD {fw}")
    out["dmd_eig_im"] = (("dlc", "mode"), np.array(eig_im), "1", f"Im lambda, full-rank DMD {fw}")
    out["dmd_omega"] = (("dlc", "mode"), np.array(omega), "rad/s", "Im s = Im ln(lambda) / dt")
    out["dmd_amp_heave"] = (
        ("dlc", "mode"),
        np.array(amp_h),
        "1",
        "heave-weighted mode amplitude |b_i| |Phi_heave,i| (modes sorted by it)",
    )
    out["dmd_freq_heave"] = (("dlc",), np.array(f_dmd), "rad/s", f"DMD dominant heave, {fw}")
    out["fft_amp"] = (
        ("dlc", "f_fft"),
        np.array(fft_amp)[:, keep_fft],
        "m",
        f"FFT amplitude of heave, {fw} (Hann, zero-padded x16)",
    )
    out["fft_peak"] = (("dlc",), np.array(fft_pk), "rad/s", f"FFT peak of heave, {fw}")
    ww = f"{cfg.welch_window[0]:.0f}-{cfg.welch_window[1]:.0f} s"
    out["welch_psd"] = (
        ("dlc", "f_welch"),
        np.array(psd)[:, keep_w] / (2 * np.pi),
        "m2 s/rad",
        f"Welch PSD of heave, {ww} (nperseg {cfg.welch_nperseg})",
    )
    out["welch_peak"] = (("dlc",), np.array(w_pk), "rad/s", f"Welch peak of heave, {ww}")

    # Fig. 9 (C1): singular values and cumulative energy of the 16 clean states
    svs, ens = [], []
    for d in dlcs:
        z, _, _ = _zscore(state_matrix(_span(recs[d], *cfg.svd_window), "truth"))
        sig = np.linalg.svd(z[:, :-1], compute_uv=False)
        svs.append(sig)
        ens.append(np.cumsum(sig**2) / np.sum(sig**2))
    coords["sv_index"] = np.arange(1, len(STATES) + 1)
    sw = f"{cfg.svd_window[0]:.0f}-{cfg.svd_window[1]:.0f} s"
    out["sv"] = (("dlc", "sv_index"), np.array(svs), "1", f"singular values of X, {sw}")
    out["sv_energy"] = (("dlc", "sv_index"), np.array(ens), "1", "cumulative energy fraction")

    # Figs. 10, 11 (C5): constant rank-r DMDc on DLC1's ROM window, free run from its start
    win = _span(recs[cfg.regular], *cfg.rom_window)
    x_phys = state_matrix(win, "truth")
    z, mean, std = _zscore(x_phys)
    u = _inputs(win)
    model = fit_dmdc(z, u[:, :-1], rank=cfg.rank, dt=DT)
    run = predict(model, z[:, 0], u[:, :-1])
    pred = run.T * std + mean
    coords["col"] = list(STATES)
    coords["input"] = list(INPUTS)
    coords["t_rom"] = win["time"].values
    out["A"] = (("row", "col"), model.A, "1", f"identified A (rank {cfg.rank}, normalized)")
    out["B"] = (("row", "input"), model.B, "1", f"identified B (rank {cfg.rank}, normalized)")
    idx = [STATES.index(c) for c in disp]
    out["rom_truth"] = (("t_rom", "channel"), x_phys[:, idx], "", "true response")
    out["rom_pred"] = (("t_rom", "channel"), pred[:, idx], "", "constant-(A, B) free run")
    out["rom_rel_err"] = (
        ("channel",),
        _rel_rms(pred[:, idx], x_phys[:, idx]),
        "1",
        "RMS(error) / RMS(truth - mean) of the free run",
    )
    err = np.abs(pred[:, idx] - x_phys[:, idx]).mean(axis=0)
    out["rom_rel_err_value"] = (
        ("channel",),
        err / np.abs(x_phys[:, idx]).mean(axis=0),
        "1",
        "mean |error| / mean |truth| of the free run (relative to the value)",
    )

    # Fig. 13 (C6): the plain KF on that constant model, H = I, sigma = 0.5
    kf_truth, kf_meas, kf_est = _constant_model_kf(model, z, u, cfg.kf_seed)
    for name, v in (("kf_truth", kf_truth), ("kf_meas", kf_meas), ("kf_est", kf_est)):
        out[name] = (("t_rom", "channel"), v[:, idx], "1", f"{name[3:]}, normalized (Fig. 13)")

    # Figs. 12, 17 (C8): DMD forecasts after 600 training snapshots
    n_tr, n_pr = cfg.forecast_train, cfg.forecast_steps
    horizons = np.array([1.0, 2.0, 5.0, 10.0])
    fc_t, fc_p, fc_e = [], [], []
    for d in dlcs:
        t0 = cfg.forecast_start
        win = _span(recs[d], t0, t0 + (n_tr + n_pr) * DT)
        x_phys = state_matrix(win, "truth")
        z, mean, std = _zscore(x_phys[:n_tr])
        res = fit_dmd(z, DT, rank=cfg.forecast_rank or cfg.rank)
        pred = _dmd_forecast(res.modes, res.eigs, z, n_pr).T * std + mean
        fc_t.append(x_phys[:, idx])
        fc_p.append(pred[:, idx])
        scale = x_phys[:n_tr, idx].std(axis=0)
        errs = []
        for h in horizons:
            k = n_tr + int(round(h / DT))
            rms = np.sqrt(np.mean((pred[n_tr:k, idx] - x_phys[n_tr:k, idx]) ** 2, axis=0))
            errs.append(rms / np.where(scale > 0, scale, np.nan))
        fc_e.append(errs)
    coords["fc_step"] = np.arange(n_tr + n_pr)
    coords["fc_horizon"] = horizons
    out["fc_truth"] = (("dlc", "fc_step", "channel"), np.array(fc_t), "", "true response")
    out["fc_pred"] = (
        ("dlc", "fc_step", "channel"),
        np.array(fc_p),
        "",
        f"DMD reconstruction (steps < {n_tr}, optimal amplitudes) and forecast from the last "
        "training snapshot",
    )
    out["fc_rel_err"] = (
        ("dlc", "fc_horizon", "channel"),
        np.array(fc_e),
        "1",
        "RMS forecast error over the horizon / std of the truth over the training window",
    )

    # Fig. 16 (C7): one (A, B) identified on the stochastic record, run on
    win = _span(recs[cfg.stochastic], cfg.fixed_start, cfg.fixed_end)
    x_phys = state_matrix(win, "truth")
    z_id, mean, std = _zscore(x_phys[:n_tr])
    u_all = np.column_stack([win[n].values for n in INPUTS])
    um, us = u_all[:n_tr].mean(axis=0), u_all[:n_tr].std(axis=0)
    us = np.where(us > 1e-12, us, 1.0)
    u_all = ((u_all - um) / us).T
    fixed = fit_dmdc(z_id, u_all[:, : n_tr - 1], rank=cfg.rank, dt=DT)
    run = predict(fixed, z_id[:, 0], u_all[:, :-1]).T * std + mean
    t = win["time"].values
    coords["t_fixed"] = t
    out["fixed_truth"] = (("t_fixed", "channel"), x_phys[:, idx], "", "true response")
    out["fixed_pred"] = (("t_fixed", "channel"), run[:, idx], "", "fixed-(A, B) free run")
    hv = disp.index("PtfmHeave")
    ident_end = t[n_tr - 1]
    spans = [
        (t <= ident_end),
        (t > ident_end) & (t <= cfg.fixed_split),
        (t > cfg.fixed_split),
    ]
    coords["fixed_span"] = [
        f"{t[0]:.0f}-{ident_end:.0f} s (identification)",
        f"{ident_end:.0f}-{cfg.fixed_split:.0f} s",
        f"{cfg.fixed_split:.0f}-{t[-1]:.0f} s",
    ]
    out["fixed_corr"] = (
        ("fixed_span",),
        np.array([_corr(run[m, idx[hv]], x_phys[m, idx[hv]]) for m in spans]),
        "1",
        "correlation of the fixed-model heave with the true heave",
    )

    # natural periods of the built-in simulator vs their targets
    dofs, per, lo_, hi_, zeta = _natural(source)
    coords["dof"] = dofs
    out["natural_period"] = (("dof",), per, "s", "natural period (parked linear system)")
    out["natural_target_lo"] = (("dof",), lo_, "s", "target range, low")
    out["natural_target_hi"] = (("dof",), hi_, "s", "target range, high")
    out["natural_damping"] = (("dof",), zeta, "1", "damping ratio")

    ds = xr.Dataset(coords=coords)
    for name, (dims, values, unit, long) in out.items():
        ds[name] = (dims, np.asarray(values, float), {"units": unit, "long_name": long})
    for name in ("response", "stat_mean", "stat_std", "rom_truth", "rom_pred"):
        ds[name].attrs["units"] = "see channel_units"
    for name in ("fc_truth", "fc_pred", "fixed_truth", "fixed_pred"):
        ds[name].attrs["units"] = "see channel_units"
    ds = ds.assign_coords(channel_units=("channel", [units(c) for c in disp]))
    ds["t_wind"].attrs.update(units="s", long_name="time")
    for c in ("t_resp", "t_rom", "t_fixed"):
        ds[c].attrs.update(units="s", long_name="simulation time")
    ds["f_fft"].attrs.update(units="rad/s", long_name="angular frequency")
    ds["f_welch"].attrs.update(units="rad/s", long_name="angular frequency")
    ds["height"].attrs.update(units="m", long_name="height above still water")
    ds["fc_horizon"].attrs.update(units="s", long_name="forecast horizon")
    ds["fc_step"].attrs.update(units="1", long_name=f"step after {cfg.forecast_start:.0f} s")
    settings = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(cfg).items()}
    ds.attrs.update(
        {
            "title": "the paper's single-window analyses (figures 5-17, Table 2)",
            "Conventions": "CF-1.10",
            "result_kind": KIND,
            "protocol": "clean simulated states, each window z-scored by its own mean and std",
            "settings": repr(settings),
            "dt": DT,
            "source": str(r2.attrs.get("source", "")),
            "generator_version": str(r2.attrs.get("generator_version", "")),
            "record_cache_keys": repr({d: recs[d].attrs.get("cache_key", "") for d in dlcs}),
            "rom_dropped_inputs": repr(
                [n for n, d in zip(INPUTS, model.dropped, strict=True) if d]
            ),
            "workbench_version": __version__,
            "comment": str(recs[cfg.regular].attrs.get("comment", "")),
        }
    )
    return ds


def _natural(source) -> tuple[list[str], np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Natural periods of the built-in simulator and their targets (NaN for other sources)."""
    from workbench.data.simulate import SimulatorParams
    from workbench.data.simulate.params import NATURAL_PERIOD_TARGETS
    from workbench.data.sources import BuiltinSource, simulator_model

    dofs = list(NATURAL_PERIOD_TARGETS)
    nan = np.full(len(dofs), np.nan)
    if source is not None and not isinstance(source, BuiltinSource):
        return dofs, nan, nan.copy(), nan.copy(), nan.copy()
    params = getattr(source, "params", None) or SimulatorParams()
    modes = {m["dof"]: m for m in simulator_model(params).natural_modes()}
    per = np.array([modes[d]["period"] if d in modes else np.nan for d in dofs])
    zeta = np.array([modes[d]["damping_ratio"] if d in modes else np.nan for d in dofs])
    lo = np.array([NATURAL_PERIOD_TARGETS[d][0] for d in dofs], float)
    hi = np.array([NATURAL_PERIOD_TARGETS[d][1] for d in dofs], float)
    return dofs, per, lo, hi, zeta
