"""Causal inputs of the physics baseline: wave excitation and rotor-effective wind from the past.

The simulator's linear model (:mod:`workbench.data.simulate.linear`) is driven by the
first-order wave excitation F(t) and the rotor-effective wind U_r(t). Both are linear filters of
the measured signals with a *non-causal* frequency response: the WAMIT excitation X(w) per unit
wave amplitude at the platform origin (a wave reaches the upwave columns before the origin),
and the zero-phase rotor-averaging filter sqrt(F(f)) of the hub-point wind. The oracle inputs
(:func:`~workbench.data.simulate.linear.physics_inputs`) apply them by FFT over the whole
record. Here each is replaced by the causal FIR filter (taps at lags 0, dt, 2 dt, ... only, no
preview) that minimises the expected squared error for the spectrum of its input — the
finite-length causal Wiener filter:

    min_h E|y(t) - sum_j h_j x(t - j dt)|^2,   y = G x,

whose normal equations are Toeplitz (solved by Levinson recursion):

    sum_j h_j R_xx((i - j) dt) = R_yx(i dt),   i = 0 .. N - 1,
    R_xx(tau) = int S_x(f) cos(2 pi f tau) df,
    R_yx(tau) = int S_x(f) Re(G(f) e^{2 pi i f tau}) df.

A small ridge ``R_xx(0) *= 1 + ridge`` (a white-noise floor) keeps the system well conditioned.
The expected error variance is Var(y) - h . R_yx.

Why not a rational fit of X(w) alone (vector fitting): a causal stable fit of the excitation
over the simulator's wave band (0.11-3.2 rad/s) with a uniform weight leaves 35-60 % relative
error at any order — the response is non-causal (its causal least-squares FIR, 80 s long, has
the same error). A causal filter can only do better by knowing which frequencies matter: the
sea spectrum, estimated here from the past elevation (Welch), lets the filter exploit the
predictability of a narrow-band sea. Regular waves are matched to 1 %; JONSWAP seas to 15-60 %
(docs/physics_baseline.md).

Wind: the design spectrum is the IEC Kaimal spectrum at the past mean hub wind (its shape does
not depend on the turbulence level, which scales input and target alike; a Welch estimate over
a few hundred seconds cannot resolve the 0.01 Hz scale of the rotor averaging). The past mean
passes with gain 1, deviations through the filter, as in the oracle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import solve_toeplitz

from workbench.data.schema import DT
from workbench.data.simulate.waves import excitation_transfer
from workbench.data.simulate.wind import kaimal, rotor_averaging
from workbench.errors import DataError
from workbench.models.frequency import welch

#: Frequency grid of the wind design (2^16 bins at 40 Hz: 0.015 mHz spacing, period 1638 s).
_WIND_GRID = 2**16


def wiener_fir(
    spectrum: np.ndarray, cross: np.ndarray, n: int, n_taps: int, ridge: float = 1e-3
) -> tuple[np.ndarray, np.ndarray]:
    """Causal FIR Wiener filter from one-sided spectra on an FFT grid.

    Parameters
    ----------
    spectrum : numpy.ndarray
        (n // 2 + 1,) one-sided power spectral density S_x(f_k) of the input times the bin
        width, at f_k = k / (n dt).
    cross : numpy.ndarray
        (n // 2 + 1, p) complex G(f_k) S_x(f_k) (same scaling), G the target filter.
    n : int
        Length of the FFT grid; the covariances are periodic in n dt (keep it > 2 taps).
    n_taps : int
        Number of taps N (lags 0 .. N - 1 steps).
    ridge : float
        Relative white-noise floor added to R_xx(0).

    Returns
    -------
    taps : numpy.ndarray
        (N, p) filter taps h_j (y^(t) = sum_j h_j x(t - j dt)).
    error_var : numpy.ndarray
        (p,) expected error variance Var(y) - h . R_yx (without the ridge's noise).

    Notes
    -----
    Covariances by one inverse FFT: sum_k Re(c_k e^{2 pi i k j / n}) = n/2 irfft(c~)_j with
    c~_0 = 2 c_0 and c~_(n/2) = 2 c_(n/2).
    """
    if n_taps >= n // 2:
        raise ValueError(f"n_taps ({n_taps}) must be below half the FFT grid ({n}).")
    r_xx = _lag_sum(spectrum, n)[:n_taps]
    r_yx = _lag_sum(cross, n)[:n_taps]
    var_y = np.sum(np.abs(cross) ** 2 / np.where(spectrum > 0, spectrum, np.inf)[:, None], axis=0)
    if not r_xx[0] > 0:
        raise DataError("the input of a Wiener filter has no power (a constant signal).")
    col = r_xx.copy()
    col[0] *= 1.0 + ridge
    taps = solve_toeplitz(col, r_yx)
    taps = taps.reshape(n_taps, -1)
    return taps, var_y - np.sum(taps * r_yx.reshape(n_taps, -1), axis=0)


def _lag_sum(c: np.ndarray, n: int) -> np.ndarray:
    """sum_k Re(c_k exp(2 pi i k j / n)) for j = 0 .. n - 1 (along the first axis)."""
    ct = np.array(c, dtype=complex)
    ct[0] *= 2.0
    ct[-1] *= 2.0
    return 0.5 * n * np.fft.irfft(ct, n=n, axis=0)


def causal_filter(x: np.ndarray, taps: np.ndarray, start: int = 0, fill: float = 0.0) -> np.ndarray:
    """Causal convolution y_k = sum_j h_j x_(k-j) by direct summation, for steps k >= start.

    Parameters
    ----------
    x : numpy.ndarray
        (T,) input (values before step 0 taken as 0).
    taps : numpy.ndarray
        (N, p) taps.
    start : int
        First step computed; earlier rows are ``fill``.
    fill : float
        Value of the rows before ``start``.

    Returns
    -------
    numpy.ndarray
        (T, p); row k is computed from x_(k-N+1) .. x_k alone (direct summation, no FFT), so
        changing the input after step k leaves it unchanged to the last bit.
    """
    n_taps = taps.shape[0]
    lo = max(0, start - n_taps + 1)
    xp = np.concatenate([np.zeros(n_taps - 1 - (start - lo)), x[lo:]])
    out = np.full((x.size, taps.shape[1]), float(fill))
    for j in range(taps.shape[1]):
        out[start:, j] = np.convolve(xp, taps[:, j], "valid") if np.any(taps[:, j]) else 0.0
    return out


@dataclass(frozen=True)
class ExcitationFilter:
    """Causal FIR estimate of the first-order wave excitation from the past wave elevation.

    Attributes
    ----------
    taps : numpy.ndarray
        (N, 6) taps, N/m (N m/m) per step.
    error_var, force_var : numpy.ndarray
        (6,) expected error variance and variance of the excitation under the design spectrum.
    white_var : numpy.ndarray
        (6,) per-step variance of the white noise whose spectral level (2 q dt) equals the
        peak of the error spectrum S_eta |X - H|^2 (a process noise that covers the error at
        every frequency).
    dt : float
        Step, s.
    """

    taps: np.ndarray
    error_var: np.ndarray
    force_var: np.ndarray
    white_var: np.ndarray
    dt: float = DT

    @classmethod
    def design(
        cls,
        elevation: np.ndarray,
        length_s: float = 30.0,
        ridge: float = 1e-3,
        segment_s: float = 100.0,
        dt: float = DT,
    ) -> ExcitationFilter:
        """Design the filter for the sea seen in a stretch of past wave elevation.

        Parameters
        ----------
        elevation : numpy.ndarray
            (T,) wave elevation at the platform origin over the design window, m.
        length_s : float
            Filter length, s.
        ridge : float
            Relative white-noise floor of the design (:func:`wiener_fir`).
        segment_s : float
            Welch segment length for the sea spectrum, s (frequency resolution 1 / segment_s).
        dt : float
            Step, s.

        Returns
        -------
        ExcitationFilter
        """
        nper = int(round(segment_s / dt))
        if elevation.size < nper or not np.all(np.isfinite(elevation)):
            raise DataError(
                f"the wave filter design needs {segment_s:g} s of finite elevation, got "
                f"{elevation.size * dt:g} s."
            )
        f, p = welch(elevation, fs=1.0 / dt, nperseg=nper)
        s = p * (f[1] - f[0])
        x = excitation_transfer(2 * np.pi * f)
        taps, err = wiener_fir(s, x * s[:, None], nper, int(round(length_s / dt)), ridge)
        force_var = np.sum(np.abs(x) ** 2 * s[:, None], axis=0)
        h = np.fft.rfft(taps, n=nper, axis=0)  # H(f_k) on the Welch grid
        white = np.max(p[:, None] * np.abs(x - h) ** 2, axis=0) / (2 * dt)
        return cls(taps, np.maximum(err, 0.0), force_var, white, dt)

    def response(self, omega: np.ndarray) -> np.ndarray:
        """Frequency response H(w) = sum_j h_j exp(-i w j dt), shape (k, 6)."""
        lag = np.arange(self.taps.shape[0]) * self.dt
        return np.exp(-1j * np.outer(omega, lag)) @ self.taps

    def band_error(self, band: tuple[float, float] = (0.11, 3.2), n: int = 400) -> np.ndarray:
        """Relative error ||H - X|| / ||X|| over a frequency band, uniform weight, per DOF.

        Parameters
        ----------
        band : tuple of float
            rad/s (default: the simulator's wave band).
        n : int
            Points of the uniform frequency grid.

        Returns
        -------
        numpy.ndarray
            (6,); NaN for a DOF without excitation.
        """
        w = np.linspace(band[0], band[1], n)
        x = excitation_transfer(w)
        num = np.linalg.norm(self.response(w) - x, axis=0)
        den = np.linalg.norm(x, axis=0)
        return np.where(den > 0, num / np.where(den > 0, den, 1.0), np.nan)

    def relative_error(self) -> np.ndarray:
        """Expected relative RMS error sqrt(error_var / force_var) under the design sea, (6,)."""
        ok = self.force_var > 0
        return np.where(ok, np.sqrt(self.error_var / np.where(ok, self.force_var, 1.0)), np.nan)

    def apply(self, elevation: np.ndarray, start: int = 0) -> np.ndarray:
        """Excitation estimate (T, 6) from the elevation (T,), causal, 0 before ``start``.

        Parameters
        ----------
        elevation : numpy.ndarray
            (T,) wave elevation, m.
        start : int
            First step computed.

        Returns
        -------
        numpy.ndarray
        """
        return causal_filter(elevation, self.taps, start)


@dataclass(frozen=True)
class RotorWindFilter:
    """Causal FIR estimate of the rotor-effective wind from the past hub-point wind.

    The Kaimal spectrum's shape depends on the mean wind only (sigma scales the input and
    the target alike), so one design serves every turbulence level at that mean.

    Attributes
    ----------
    taps : numpy.ndarray
        (N,) taps applied to the deviation from a reference level.
    error_ratio : float
        Expected error variance of the estimate per unit hub-wind variance.
    mean : float
        Mean wind of the design spectrum, m/s.
    """

    taps: np.ndarray
    error_ratio: float
    mean: float

    @classmethod
    def design(
        cls,
        mean: float,
        radius: float,
        hub_height: float,
        length_s: float = 30.0,
        ridge: float = 1e-3,
        dt: float = DT,
    ) -> RotorWindFilter:
        """Design the filter for Kaimal turbulence at a mean wind.

        Parameters
        ----------
        mean : float
            Mean hub wind of the design spectrum, m/s (at least 1).
        radius, hub_height : float
            Rotor radius and hub height, m.
        length_s : float
            Filter length, s.
        ridge : float
            Relative white-noise floor of the design (:func:`wiener_fir`).
        dt : float
            Step, s.

        Returns
        -------
        RotorWindFilter
        """
        u_ref = max(float(mean), 1.0)
        f = np.fft.rfftfreq(_WIND_GRID, dt)
        s = np.zeros_like(f)
        s[1:] = kaimal(f[1:], u_ref, 1.0, hub_height) * f[1]  # unit sigma
        g = np.sqrt(rotor_averaging(f, u_ref, radius, hub_height))
        taps, err = wiener_fir(s, (g * s)[:, None], _WIND_GRID, int(round(length_s / dt)), ridge)
        return cls(taps[:, 0], max(float(err[0]), 0.0) / float(np.sum(s)), u_ref)

    def apply(self, wind: np.ndarray, reference: float, start: int = 0) -> np.ndarray:
        """Rotor-effective wind estimate (T,) from the hub wind (T,), causal.

        Parameters
        ----------
        wind : numpy.ndarray
            (T,) hub-point wind, m/s.
        reference : float
            Level passed with unit gain (the past mean), m/s.
        start : int
            First step computed (earlier steps hold the reference).

        Returns
        -------
        numpy.ndarray
        """
        dev = causal_filter(wind - reference, self.taps[:, None], start)[:, 0]
        return reference + dev


def causal_inputs(
    wave: np.ndarray,
    wind: np.ndarray,
    design: slice,
    wind_filter: RotorWindFilter,
    *,
    start: int = 0,
    length_s: float = 30.0,
    ridge: float = 1e-3,
    dt: float = DT,
) -> tuple[np.ndarray, np.ndarray, ExcitationFilter, float]:
    """Wave excitation and rotor-effective wind by causal filters designed on a past window.

    Parameters
    ----------
    wave, wind : numpy.ndarray
        (T,) wave elevation (m) and hub-point wind (m/s) of the record.
    design : slice
        Steps the filters are designed from (before the first estimate that is used): the sea
        spectrum of the wave filter, the wind's reference level and variance.
    wind_filter : RotorWindFilter
        Rotor-averaging filter (designed for the mean of ``wind[design]``).
    start : int
        First step computed (earlier steps: zero excitation, the wind reference).
    length_s : float
        Length of the wave filter, s.
    ridge : float
        Relative white-noise floor of the wave filter's design.
    dt : float
        Step, s.

    Returns
    -------
    force : numpy.ndarray
        (T, 6) excitation estimate; row k uses the elevation up to step k only.
    rotor : numpy.ndarray
        (T,) rotor-effective wind estimate; element k uses the wind up to step k only.
    wave_filter : ExcitationFilter
        The wave filter (its expected errors).
    wind_error_var : float
        Expected error variance of the rotor-effective wind, (m/s)^2.
    """
    past = wind[design]
    if past.size == 0 or not np.all(np.isfinite(past)):
        raise DataError("the rotor-wind filter needs a finite past hub wind.")
    if np.allclose(wave[design], 0.0):  # still water: no excitation to estimate
        wf = ExcitationFilter(np.zeros((1, 6)), np.zeros(6), np.zeros(6), np.zeros(6), dt)
    else:
        wf = ExcitationFilter.design(wave[design], length_s, ridge, dt=dt)
    reference = float(np.mean(past))
    rotor = wind_filter.apply(wind, reference, start)
    return wf.apply(wave, start), rotor, wf, wind_filter.error_ratio * float(np.var(past))
