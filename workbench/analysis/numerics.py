"""Windows, z-scores and the small numerical steps of the paper's single-window analyses."""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.data.schema import INPUTS
from workbench.errors import ConfigError


def span(rec: xr.Dataset, lo: float, hi: float) -> xr.Dataset:
    """The samples of a record with lo <= t < hi (to 1e-9 s).

    Parameters
    ----------
    rec : xarray.Dataset
        A record.
    lo, hi : float
        The window, s.

    Returns
    -------
    xarray.Dataset

    Raises
    ------
    ConfigError
        If the window holds fewer than 10 samples of the record.
    """
    t = rec["time"].values
    keep = (t >= lo - 1e-9) & (t < hi - 1e-9)
    if keep.sum() < 10:
        raise ConfigError(
            f"the {rec.attrs.get('dlc', '')} record ({t[0]:.0f}-{t[-1]:.0f} s) does not cover "
            f"{lo:.0f}-{hi:.0f} s."
        )
    return rec.isel(time=np.nonzero(keep)[0])


def zscore(x: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Z-score the columns of a window: (T, n) -> z (n, T), mean, std (constant: std 1)."""
    mean, std = x.mean(axis=0), x.std(axis=0)
    std = np.where(std > 1e-12 * np.maximum(1.0, np.abs(mean)), std, 1.0)
    return ((x - mean) / std).T, mean, std


def zscored_inputs(win: xr.Dataset) -> np.ndarray:
    """The two inputs of a window, z-scored by the window's own mean and std, (2, T)."""
    u = np.column_stack([win[n].values for n in INPUTS])
    return zscore(u)[0]


def fft_amplitude(signal: np.ndarray, dt: float, pad: int = 16) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum of a Hann-windowed, zero-padded, mean-removed signal (Fig. 8).

    Parameters
    ----------
    signal : numpy.ndarray
        (T,) samples.
    dt : float
        Sample step, s.
    pad : int
        Zero-padding factor (FFT length ``pad * T``).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Angular frequencies (rad/s) and amplitudes (the signal's unit).
    """
    x = np.asarray(signal, float)
    w = np.hanning(x.size)
    nfft = pad * x.size
    amp = 2 * np.abs(np.fft.rfft((x - x.mean()) * w, nfft)) / w.sum()
    return 2 * np.pi * np.fft.rfftfreq(nfft, dt), amp


def rel_rms(pred: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """RMS(pred - truth) / RMS(truth - mean(truth)) per column (relative error; C5).

    Parameters
    ----------
    pred, truth : numpy.ndarray
        (T, n) prediction and truth.

    Returns
    -------
    numpy.ndarray
        (n,); NaN for a constant truth column.
    """
    den = np.sqrt(np.mean((truth - truth.mean(axis=0)) ** 2, axis=0))
    return np.sqrt(np.mean((pred - truth) ** 2, axis=0)) / np.where(den > 0, den, np.nan)


def dmd_forecast(phi: np.ndarray, lam: np.ndarray, z: np.ndarray, steps: int) -> np.ndarray:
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


def corr(a: np.ndarray, b: np.ndarray) -> float:
    """Pearson correlation of two signals (Fig. 16; C7).

    Parameters
    ----------
    a, b : numpy.ndarray
        (T,) signals.

    Returns
    -------
    float
        NaN when either is constant.
    """
    a, b = a - a.mean(), b - b.mean()
    den = np.sqrt((a * a).sum() * (b * b).sum())
    return float((a * b).sum() / den) if den > 0 else float("nan")


def constant_model_kf(model, z: np.ndarray, u: np.ndarray, seed: int):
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
