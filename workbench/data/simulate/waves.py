"""Waves: regular Airy and JONSWAP seas, and first-order wave excitation from WAMIT.

Elevation at the platform reference point, eta(t) = sum_k a_k cos(w_k t + phi_k), synthesised
on the frequency grid w_k = k * 2 pi / T of the record (T = record length), so one inverse FFT
gives the whole record (it is periodic in T, as OpenFAST's wave kinematics are). Amplitudes are
deterministic, a_k = sqrt(2 S(w_k) dw) (OpenFAST's default ``WaveNDAmp = False``), phases are
uniform random from the seed; the spectrum is cut to the band of ``SimulatorParams.wave_cutoff``.

Excitation: F_j(t) = Re sum_k X_j(w_k) a_k exp(i (w_k t + phi_k)), with X_j the WAMIT
first-order excitation per unit amplitude of [HD] for the 0 deg heading (diffraction +
Froude-Krylov, interpolated linearly in w on the WAMIT grid; zero outside it). Second-order
(difference-frequency, mean drift) forces, which OpenFAST includes, are not modelled.
"""

from __future__ import annotations

import numpy as np

from workbench.data.simulate.params import tables
from workbench.errors import ConfigError


def jonswap(omega: np.ndarray, hs: float, tp: float, gamma: float) -> np.ndarray:
    """One-sided JONSWAP spectrum S(w) in m^2 s/rad (IEC 61400-3-1 annex B, DNV-RP-C205 3.5.5).

    Parameters
    ----------
    omega : numpy.ndarray
        Angular frequencies, rad/s (> 0).
    hs, tp : float
        Significant wave height (m) and peak period (s), both positive.
    gamma : float
        Peak-shape factor (>= 1).

    Returns
    -------
    numpy.ndarray
        Spectral density.

    Notes
    -----
    S(w) = (1 - 0.287 ln gamma) (5/16) Hs^2 wp^4 w^-5 exp(-5/4 (w/wp)^-4) gamma^r,
    r = exp(-(w - wp)^2 / (2 sigma^2 wp^2)), sigma = 0.07 (w <= wp) or 0.09; its integral is
    Hs^2/16 to the accuracy of the normalising factor (about 1 % for gamma <= 5).
    """
    if hs <= 0 or tp <= 0:
        raise ConfigError(f"JONSWAP needs positive Hs and Tp, got Hs={hs!r} m, Tp={tp!r} s.")
    if gamma < 1:
        raise ConfigError(f"JONSWAP peak-shape gamma must be >= 1, got {gamma!r}.")
    w = np.asarray(omega, float)
    wp = 2 * np.pi / tp
    with np.errstate(divide="ignore", over="ignore", invalid="ignore"):
        sigma = np.where(w <= wp, 0.07, 0.09)
        r = np.exp(-((w - wp) ** 2) / (2 * sigma**2 * wp**2))
        s = (
            (1 - 0.287 * np.log(gamma))
            * 5
            / 16
            * hs**2
            * wp**4
            * w**-5
            * np.exp(-1.25 * (w / wp) ** -4)
            * gamma**r
        )
    return np.where(w > 0, s, 0.0)


def _grid(duration: float, dt: float) -> tuple[int, np.ndarray]:
    n = int(round(duration / dt))
    omega = 2 * np.pi * np.fft.rfftfreq(n, dt)
    return n, omega


def wave_components(
    kind: str,
    hs: float,
    tp: float,
    gamma: float,
    duration: float,
    dt: float,
    seed: int,
    cutoff: tuple[float, float],
) -> tuple[int, np.ndarray, np.ndarray]:
    """Complex amplitudes c_k (eta = Re sum c_k e^{i w_k t}) on the record's FFT grid.

    Parameters
    ----------
    kind : {"regular", "jonswap", "still"}
        Wave model; for ``regular`` ``hs`` is the wave height H and ``tp`` the period (rounded
        to the nearest grid frequency, exact for periods dividing the record).
    hs, tp, gamma : float
        Height, period, JONSWAP peak shape.
    duration, dt : float
        Record length and time step, s.
    seed : int
        Seed of the random phases.
    cutoff : tuple of float
        Spectral band kept, rad/s.

    Returns
    -------
    n : int
        Number of samples.
    omega : numpy.ndarray
        Grid frequencies (rad/s), length n // 2 + 1.
    c : numpy.ndarray
        Complex amplitudes at those frequencies.
    """
    n, omega = _grid(duration, dt)
    c = np.zeros(omega.size, complex)
    if kind == "still":
        return n, omega, c
    rng = np.random.default_rng(seed)
    if kind == "regular":
        if hs <= 0 or tp <= 0:
            raise ConfigError(f"a regular wave needs positive H and T, got H={hs!r} m, T={tp!r} s.")
        k = int(round(2 * np.pi / tp / omega[1]))
        c[k] = hs / 2 * np.exp(1j * rng.uniform(0, 2 * np.pi))
        return n, omega, c
    if kind != "jonswap":
        raise ConfigError(f"unknown wave model {kind!r}; expected 'regular', 'jonswap' or 'still'.")
    dw = omega[1]
    band = (omega >= cutoff[0]) & (omega <= cutoff[1])
    amp = np.sqrt(2 * jonswap(omega[band], hs, tp, gamma) * dw)
    c[band] = amp * np.exp(1j * rng.uniform(0, 2 * np.pi, band.sum()))
    return n, omega, c


def synthesize(
    omega: np.ndarray, c: np.ndarray, n: int, transfer: np.ndarray | None = None
) -> np.ndarray:
    """Time series Re sum_k H(w_k) c_k e^{i w_k t} at t = j dt, j = 0..n-1, by one inverse FFT.

    Parameters
    ----------
    omega, c : numpy.ndarray
        Grid and complex amplitudes from :func:`wave_components`.
    n : int
        Number of samples.
    transfer : numpy.ndarray, optional
        Transfer function H(w_k) (broadcast over trailing axes), e.g. the excitation (k, 6).

    Returns
    -------
    numpy.ndarray
        Shape (n,) or (n, ...) for a multi-channel transfer function.
    """
    spec = c if transfer is None else c[:, None] * transfer
    # irfft computes (1/n) sum over the full spectrum; a one-sided Re sum needs factor n/2 on
    # k > 0 and n on k = 0 (and the Nyquist bin, which is zero here).
    full = spec * (n / 2.0)
    full[0] = spec[0] * n
    return np.fft.irfft(full, n=n, axis=0)


def excitation_transfer(omega: np.ndarray) -> np.ndarray:
    """WAMIT first-order excitation X_j(w) per unit wave amplitude at heading 0, shape (k, 6)."""
    t = tables()
    w0 = t["omega"].values
    x = t["excitation_re"].values + 1j * t["excitation_im"].values
    out = np.zeros((omega.size, 6), complex)
    inside = (omega >= w0.min()) & (omega <= w0.max())
    for j in range(6):
        out[inside, j] = np.interp(omega[inside], w0, x[:, j].real) + 1j * np.interp(
            omega[inside], w0, x[:, j].imag
        )
    return out
