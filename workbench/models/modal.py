"""Modal analysis of discrete-time eigenvalues (method.md §2).

For a discrete eigenvalue lambda of a model sampled at dt: continuous eigenvalue
s = ln(lambda) / dt, angular frequency omega = Im s (rad/s), f = omega / 2 pi (Hz), damping
ratio zeta = -Re s / |s| (exact for a second-order mode), stable iff |lambda| < 1. The paper's
damping, zeta_paper = -Re(ln lambda) / (2 pi f dt) = -Re s / Im s = zeta / sqrt(1 - zeta^2), is
reported beside ours: the two agree below zeta ~ 0.1 and the paper's is undefined for real
lambda. (PyDMD's ``growth_rate`` returns Re(lambda)/dt, which is not Re(s); it is not used.)
Only the Im s > 0 member of each conjugate pair is listed; real eigenvalues are listed as
non-oscillatory modes (omega = 0).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr


@dataclass(frozen=True)
class ModalTable:
    """One row per mode (conjugate pairs listed once), sorted by descending amplitude.

    Attributes
    ----------
    eig : numpy.ndarray
        Discrete eigenvalues lambda (complex).
    abs_eig : numpy.ndarray
        |lambda|.
    s : numpy.ndarray
        Continuous eigenvalues ln(lambda)/dt, 1/s (complex).
    omega : numpy.ndarray
        Angular frequency Im s, rad/s.
    freq : numpy.ndarray
        Frequency, Hz.
    zeta : numpy.ndarray
        Damping ratio -Re s / |s|.
    zeta_paper : numpy.ndarray
        The paper's -Re s / Im s (NaN for real lambda).
    amplitude : numpy.ndarray
        |b_i| (or a channel-weighted amplitude, see :func:`modal_table`).
    stable : numpy.ndarray
        |lambda| < 1.
    index : numpy.ndarray
        Position of the mode in the source eigenvalue array.
    dt : float
        Sampling interval, s.
    """

    eig: np.ndarray
    abs_eig: np.ndarray
    s: np.ndarray
    omega: np.ndarray
    freq: np.ndarray
    zeta: np.ndarray
    zeta_paper: np.ndarray
    amplitude: np.ndarray
    stable: np.ndarray
    index: np.ndarray
    dt: float

    def __len__(self) -> int:
        return int(self.eig.size)

    def to_dataset(self) -> xr.Dataset:
        """The table as an xarray dataset over dimension ``mode`` with CF attributes."""
        v = {
            "eig_real": (self.eig.real, "1", "real part of the discrete eigenvalue"),
            "eig_imag": (self.eig.imag, "1", "imaginary part of the discrete eigenvalue"),
            "abs_eig": (self.abs_eig, "1", "modulus of the discrete eigenvalue"),
            "growth": (self.s.real, "1/s", "continuous growth rate Re(ln lambda)/dt"),
            "omega": (self.omega, "rad/s", "angular frequency Im(ln lambda)/dt"),
            "freq": (self.freq, "Hz", "frequency"),
            "zeta": (self.zeta, "1", "damping ratio -Re s/|s|"),
            "zeta_paper": (self.zeta_paper, "1", "paper's damping -Re s/Im s"),
            "amplitude": (self.amplitude, "1", "mode amplitude"),
            "stable": (self.stable.astype("int8"), "1", "1 if |lambda| < 1"),
            "source_index": (self.index, "1", "index of the eigenvalue in the model"),
        }
        return xr.Dataset(
            {k: ("mode", a, {"units": u, "long_name": ln}) for k, (a, u, ln) in v.items()},
            coords={"mode": np.arange(len(self))},
            attrs={"dt": self.dt},
        )


def continuous(eigs: np.ndarray, dt: float) -> np.ndarray:
    """Continuous eigenvalues s = ln(lambda) / dt (principal branch).

    Parameters
    ----------
    eigs : numpy.ndarray
        Discrete eigenvalues.
    dt : float
        Sampling interval, s.

    Returns
    -------
    numpy.ndarray
        Complex, 1/s.
    """
    return np.log(np.asarray(eigs, complex)) / dt


def modal_table(
    eigs: np.ndarray, dt: float, amplitudes: np.ndarray | None = None, tol: float = 1e-10
) -> ModalTable:
    """Build the modal table of a set of discrete eigenvalues.

    Parameters
    ----------
    eigs : numpy.ndarray
        Discrete eigenvalues (complex).
    dt : float
        Sampling interval, s (> 0).
    amplitudes : numpy.ndarray, optional
        A non-negative amplitude per eigenvalue (e.g. |b_i|); default ones.
    tol : float
        Imaginary parts of s below ``tol * |s|`` count as real modes.

    Returns
    -------
    ModalTable
        Conjugate pairs listed once (Im s > 0 member), sorted by descending amplitude.
    """
    eigs = np.asarray(eigs, complex).ravel()
    amp = np.ones(eigs.size) if amplitudes is None else np.abs(np.asarray(amplitudes)).ravel()
    s = continuous(eigs, dt)
    real = np.abs(s.imag) <= tol * np.maximum(np.abs(s), 1e-300)
    keep = real | (s.imag > 0)
    idx = np.nonzero(keep)[0]
    idx = idx[np.argsort(-amp[idx], kind="stable")]
    s_k = s[idx]
    omega = np.where(real[idx], 0.0, s_k.imag)
    mag = np.abs(s_k)
    with np.errstate(divide="ignore", invalid="ignore"):
        zeta = np.where(mag > 0, -s_k.real / mag, np.nan)
        zeta_paper = np.where(real[idx], np.nan, -s_k.real / s_k.imag)
    return ModalTable(
        eig=eigs[idx],
        abs_eig=np.abs(eigs[idx]),
        s=s_k,
        omega=omega,
        freq=omega / (2 * np.pi),
        zeta=zeta,
        zeta_paper=zeta_paper,
        amplitude=amp[idx],
        stable=np.abs(eigs[idx]) < 1.0,
        index=idx,
        dt=float(dt),
    )
