"""Exact DMD with the singular-value energy curve and a modal table (method.md §2).

The steps are PyDMD's ``DMD(svd_rank=int(r), exact=True)`` (its default ``exact=False`` gives
projected modes) written in numpy, and tests hold them equal to PyDMD to rounding: importing
PyDMD costs about 0.8 s per process (it pulls in matplotlib and scikit-learn), and every job
runs the paper's frequency check, which is one full-rank DMD.

The rank is chosen here, explicitly or as the smallest r whose cumulative energy
sum_{i<=r} sigma_i^2 / sum sigma^2 of the first snapshot matrix reaches a fraction (default
0.95), and recorded with the whole energy curve. Frequencies and damping come from the
eigenvalues and our dt (:mod:`workbench.models.modal`), never from PyDMD's ``frequency``
(cycles per sample unless its time dictionary is set) or ``growth_rate`` (Re(lambda)/dt).

:class:`DMDResult` is an autonomous :class:`~workbench.models.linear.LinearModel`
(x_{k+1} = A x_k, m = 0): ``A`` is the real full operator Phi Lambda Phi^+ and ``B`` an (n, 0)
array, so :func:`~workbench.models.linear.predict` forecasts from any state.
:meth:`DMDResult.reconstruct` is the modal reconstruction of the record from its amplitudes
(x_k = sum_i b_i phi_i lambda_i^(k-1), from x_1 only). The delay-embedded result
(:class:`~workbench.models.hankel.HankelDMDResult`) extends this class.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from workbench.models._checks import as_snapshots, check_dt, check_rank
from workbench.models.modal import ModalTable, modal_table


def select_rank(sigma: np.ndarray, rank: int | float) -> int:
    """Truncation rank from singular values: an integer as given, or an energy fraction of sigma^2.

    Parameters
    ----------
    sigma : numpy.ndarray
        Singular values, descending.
    rank : int or float
        An integer >= 1, or a fraction in (0, 1): the smallest r with
        sum_{i<=r} sigma_i^2 >= rank * sum sigma^2.

    Returns
    -------
    int
    """
    rank = check_rank(rank, sigma.size, what="snapshot matrix")
    if isinstance(rank, int):
        return rank
    energy = np.cumsum(sigma**2) / np.sum(sigma**2)
    return int(min(np.searchsorted(energy, rank) + 1, sigma.size))


@dataclass(frozen=True)
class DMDResult:
    """Result of :func:`fit_dmd`: an autonomous linear model x_{k+1} = A x_k (method.md §2).

    Attributes
    ----------
    rank : int
        Truncation rank used.
    sigma : numpy.ndarray
        All singular values of X = [x_1 ... x_{N-1}].
    energy : numpy.ndarray
        Cumulative energy sum_{i<=r} sigma_i^2 / sum sigma^2 for r = 1..len(sigma).
    eigs : numpy.ndarray
        DMD eigenvalues (rank,).
    modes : numpy.ndarray
        Exact DMD modes Phi = X' V_r Sigma_r^-1 W, shape (n, rank).
    amplitudes : numpy.ndarray
        b = Phi^+ x_1.
    table : ModalTable
        Modal table (amplitude |b_i|).
    dt : float
        Sampling interval, s.
    A : numpy.ndarray
        (n, n) real full operator Phi Lambda Phi^+ (computed on first use).
    B : numpy.ndarray
        (n, 0): no inputs.
    """

    rank: int
    sigma: np.ndarray
    energy: np.ndarray
    eigs: np.ndarray
    modes: np.ndarray
    amplitudes: np.ndarray
    table: ModalTable
    dt: float

    @cached_property
    def A(self) -> np.ndarray:
        """(n, n) real full operator A = Phi Lambda Phi^+ (rank r)."""
        return np.real(self.modes @ (self.eigs[:, None] * np.linalg.pinv(self.modes)))

    @property
    def B(self) -> np.ndarray:
        """(n, 0) input matrix: DMD has no inputs."""
        return np.zeros((self.n, 0))

    @property
    def n(self) -> int:
        """State dimension."""
        return self.modes.shape[0]

    @property
    def m(self) -> int:
        """Input dimension (0)."""
        return 0

    def reconstruct(self, steps: int) -> np.ndarray:
        """Reconstruction x_k = sum_i b_i phi_i lambda_i^(k-1), k = 1..steps, shape (n, steps)."""
        k = np.arange(steps)
        return np.real(self.modes @ (self.amplitudes[:, None] * self.eigs[:, None] ** k[None]))

    def channel_table(self, channel: int) -> ModalTable:
        """Modal table with channel-weighted amplitudes |b_i| |Phi_{j,i}| (dominant mode of j)."""
        w = np.abs(self.amplitudes) * np.abs(self.modes[channel])
        return modal_table(self.eigs, self.dt, w)


def fit_dmd(snapshots: np.ndarray, dt: float, rank: int | float = 0.95) -> DMDResult:
    """Exact DMD of a snapshot record.

    Parameters
    ----------
    snapshots : numpy.ndarray
        Shape (n, N): states as rows, snapshots x_1 .. x_N as columns.
    dt : float
        Sampling interval, s.
    rank : int or float
        Integer rank, or an energy fraction in (0, 1) of sigma^2 (default 0.95).

    Returns
    -------
    DMDResult

    Notes
    -----
    X = [x_1 .. x_{N-1}] = U Sigma V*, truncated to r; A~ = U_r* X' V_r Sigma_r^-1;
    A~ W = W Lambda; Phi = X' V_r Sigma_r^-1 W (exact modes); b = Phi^+ x_1.
    """
    x = as_snapshots(snapshots)
    dt = check_dt(dt)
    xs, ys = x[:, :-1], x[:, 1:]
    u, sigma, vh = np.linalg.svd(xs, full_matrices=False)
    r = min(select_rank(sigma, rank), x.shape[1] - 1)
    u_r, s_r, v_r = u[:, :r], sigma[:r], vh[:r].conj().T
    yv = ys @ v_r / s_r  # X' V_r Sigma_r^-1
    eigs, w = np.linalg.eig(u_r.conj().T @ yv)  # A~ = U_r* X' V_r Sigma_r^-1
    modes = yv @ w  # exact modes
    amps = np.linalg.lstsq(modes, x[:, 0], rcond=None)[0]
    energy = np.cumsum(sigma**2) / np.sum(sigma**2)
    return DMDResult(
        rank=int(eigs.size),
        sigma=sigma,
        energy=energy,
        eigs=eigs,
        modes=modes,
        amplitudes=amps,
        table=modal_table(eigs, dt, amps),
        dt=dt,
    )
