"""Dominant-frequency identification: DMD vs FFT vs Welch (method.md §2; claims C2, C3).

The DMD estimate is the paper's: DMD of the full multi-channel snapshot record at full rank (no
Hankel embedding, no truncation); the dominant mode of channel j is argmax_i |b_i| |Phi_ji| over
the modes with Im s > 0. The FFT estimate zero-pads the (mean-removed, Hann-windowed) channel
by ``pad`` and refines the peak by parabolic interpolation of the log magnitude — a 100 s record
alone resolves only 2 pi / 100 = 0.063 rad/s. The Welch estimate uses ``nperseg`` samples per
segment (recorded) with the same peak refinement.

:func:`welch` is scipy.signal.welch's default estimate written in numpy (equal to it to
rounding, tested): importing ``scipy.signal`` costs about 0.85 s per process with SciPy 1.17,
more than the frequency check itself, and every job runs the check.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from workbench.errors import ConfigError
from workbench.models._checks import as_snapshots, check_dt
from workbench.models.dmd import fit_dmd


@dataclass(frozen=True)
class FrequencyCheck:
    """Dominant angular frequency of one channel by three methods (rad/s) and their agreement."""

    channel: int
    omega_dmd: float
    omega_fft: float
    omega_welch: float
    nperseg: int
    pad: int

    @property
    def rel_err_fft(self) -> float:
        """|omega_dmd - omega_fft| / omega_fft."""
        return abs(self.omega_dmd - self.omega_fft) / self.omega_fft

    @property
    def rel_err_welch(self) -> float:
        """|omega_dmd - omega_welch| / omega_welch."""
        return abs(self.omega_dmd - self.omega_welch) / self.omega_welch


def refine_peak(freqs: np.ndarray, power: np.ndarray) -> float:
    """Frequency of the largest peak (DC excluded), refined by a parabola through log power.

    Parameters
    ----------
    freqs : numpy.ndarray
        Evenly spaced frequencies.
    power : numpy.ndarray
        Power at ``freqs``.

    Returns
    -------
    float
        The refined peak frequency, in the units of ``freqs``.
    """
    k = int(np.argmax(power[1:])) + 1
    if 1 <= k < power.size - 1:
        a, b, c = np.log(power[k - 1 : k + 2] + 1e-300)
        denom = a - 2 * b + c
        off = 0.5 * (a - c) / denom if denom != 0 else 0.0
        return float(freqs[k] + off * (freqs[1] - freqs[0]))
    return float(freqs[k])


def fft_peak(signal: np.ndarray, dt: float, pad: int = 16) -> float:
    """Angular frequency of the largest peak of a zero-padded, Hann-windowed FFT.

    Parameters
    ----------
    signal : numpy.ndarray
        One channel.
    dt : float
        Sampling interval, s.
    pad : int
        Zero-padding factor.

    Returns
    -------
    float
        rad/s, refined by parabolic interpolation of the log power.
    """
    x = np.asarray(signal, float)
    x = (x - x.mean()) * np.hanning(x.size)
    nfft = pad * x.size
    spec = np.abs(np.fft.rfft(x, nfft)) ** 2
    return 2 * np.pi * refine_peak(np.fft.rfftfreq(nfft, dt), spec)


def welch(
    x: np.ndarray, fs: float, nperseg: int, nfft: int | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD: Hann window, 50 % overlap, mean removed per segment, mean of segments.

    The same estimate as ``scipy.signal.welch(x, fs, nperseg=nperseg, nfft=nfft)`` with its
    defaults (periodic Hann window, ``noverlap = nperseg // 2``, ``detrend="constant"``,
    density scaling; a segment longer than the record is shortened to it).

    Parameters
    ----------
    x : numpy.ndarray
        (..., N) signal(s): time on the last axis, any leading axes estimated at once.
    fs : float
        Sampling frequency, Hz.
    nperseg : int
        Samples per segment.
    nfft : int, optional
        FFT length (default ``nperseg``); zero-padding refines the frequency grid.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Frequencies f (Hz) and the (..., nfft // 2 + 1) PSD (units of x squared per Hz).
    """
    x = np.asarray(x, float)
    nperseg = int(min(nperseg, x.shape[-1]))
    nfft = int(nfft or nperseg)
    if nperseg < 1 or nfft < nperseg:
        raise ConfigError(f"Welch needs 1 <= nperseg <= nfft, got {nperseg} and {nfft}.")
    win = np.hanning(nperseg + 1)[:-1]  # periodic Hann (scipy's get_window("hann"))
    step = nperseg - nperseg // 2
    seg = sliding_window_view(x, nperseg, axis=-1)[..., ::step, :]  # (..., segments, nperseg)
    seg = seg - seg.mean(axis=-1, keepdims=True)
    seg *= win
    spec = np.fft.rfft(seg, nfft, axis=-1)
    p = spec.real**2  # |.|^2 without a square root, in place
    p += spec.imag**2
    p /= fs * np.sum(win**2)
    p[..., 1 : nfft // 2 + (nfft % 2)] *= 2.0  # one-sided: every bin but DC (and Nyquist)
    return np.fft.rfftfreq(nfft, 1.0 / fs), p.mean(axis=-2)


def welch_peak(signal: np.ndarray, dt: float, nperseg: int) -> float:
    """Angular frequency of the largest peak of the Welch PSD (Hann, 50 % overlap).

    Parameters
    ----------
    signal : numpy.ndarray
        One channel.
    dt : float
        Sampling interval, s.
    nperseg : int
        Samples per Welch segment.

    Returns
    -------
    float
        rad/s, refined by parabolic interpolation of the log PSD.
    """
    f, p = welch(np.asarray(signal, float), fs=1.0 / dt, nperseg=nperseg, nfft=8 * nperseg)
    return 2 * np.pi * refine_peak(f, p)


def dominant_dmd_frequency(snapshots: np.ndarray, dt: float, channel: int) -> float:
    """The paper's DMD dominant frequency of one channel.

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) record of all channels.
    dt : float
        Sampling interval, s.
    channel : int
        Row of the channel.

    Returns
    -------
    float
        rad/s: Im s of the mode maximising |b_i| |Phi_ji| (full-rank DMD, Im s > 0).
    """
    x = as_snapshots(snapshots)
    res = fit_dmd(x, dt, rank=int(min(x.shape[0], x.shape[1] - 1)))
    tab = res.channel_table(channel)
    osc = tab.omega > 0
    if not osc.any():
        raise ConfigError(f"channel {channel} has no oscillatory DMD mode.")
    return float(tab.omega[osc][0])


def frequency_check(
    snapshots: np.ndarray, dt: float, channel: int, nperseg: int | None = None, pad: int = 16
) -> FrequencyCheck:
    """Compare the DMD, FFT and Welch dominant frequencies of a channel.

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) record, channels as rows.
    dt : float
        Sampling interval, s.
    channel : int
        Row of the channel to check.
    nperseg : int, optional
        Welch segment length (default N // 4).
    pad : int
        FFT zero-padding factor.

    Returns
    -------
    FrequencyCheck
    """
    x = as_snapshots(snapshots)
    dt = check_dt(dt)
    if not 0 <= channel < x.shape[0]:
        raise ConfigError(f"channel {channel} is out of range for {x.shape[0]} channels.")
    seg = int(nperseg or x.shape[1] // 4)
    return FrequencyCheck(
        channel=channel,
        omega_dmd=dominant_dmd_frequency(x, dt, channel),
        omega_fft=fft_peak(x[channel], dt, pad),
        omega_welch=welch_peak(x[channel], dt, seg),
        nperseg=seg,
        pad=pad,
    )
