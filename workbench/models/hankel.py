"""Delay embedding (Hankel DMD, method.md §3) on PyDMD's ``hankel_preprocessing``.

Stacking d delayed copies of the n channels gives an (n d)-dimensional state, which lets DMD
represent more oscillations than channels, but it also introduces spurious modes: eigenvalues
with no counterpart in the un-embedded system (often heavily damped or at high frequency). The
modal table of :func:`fit_hankel_dmd` flags them by comparing each mode's continuous eigenvalue
with those of a reference model (by default the plain DMD of the same record at the same rank).

:class:`HankelDMDResult` is a :class:`~workbench.models.dmd.DMDResult` of the embedded record
(its fields, the operator A = Phi Lambda Phi^+ of the (n d)-dimensional embedded state, an
(n d, 0) ``B``, :meth:`~workbench.models.dmd.DMDResult.reconstruct`) with the delay depth and
the spurious-mode flags added; :func:`workbench.models.linear.predict` forecasts the embedded
state.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from workbench.errors import ConfigError
from workbench.models._checks import as_snapshots, check_dt
from workbench.models.dmd import DMDResult, fit_dmd, select_rank
from workbench.models.modal import continuous, modal_table


@dataclass(frozen=True)
class HankelDMDResult(DMDResult):
    """Result of :func:`fit_hankel_dmd`: the DMD of the delay-embedded record (method.md §3).

    Attributes
    ----------
    rank, sigma, energy, eigs, modes, amplitudes, table, dt, A, B
        As :class:`~workbench.models.dmd.DMDResult`, of the embedded record: ``sigma`` and
        ``energy`` of its first snapshot matrix, modes (n d x rank), A (n d x n d).
    d : int
        Delay depth (number of stacked copies).
    spurious : numpy.ndarray
        One flag per table row: no reference eigenvalue within ``tol`` (relative, in s).
    """

    d: int
    spurious: np.ndarray


def fit_hankel_dmd(
    snapshots: np.ndarray,
    dt: float,
    d: int,
    rank: int | float = 0.95,
    reference_eigs: np.ndarray | None = None,
    tol: float = 1e-3,
) -> HankelDMDResult:
    """DMD of the delay-embedded record, with spurious modes flagged.

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) record.
    dt : float
        Sampling interval, s.
    d : int
        Delay depth (>= 1; 1 is plain DMD).
    rank : int or float
        Rank of the embedded DMD, or an energy fraction of its singular values.
    reference_eigs : numpy.ndarray, optional
        Eigenvalues the genuine modes should match (default: plain DMD of the record at
        min(rank, n)).
    tol : float
        Relative distance |s - s_ref| / |s_ref| below which a mode is genuine.

    Returns
    -------
    HankelDMDResult
    """
    from pydmd import DMD
    from pydmd.preprocessing import hankel_preprocessing

    x = as_snapshots(snapshots)
    dt = check_dt(dt)
    if not (isinstance(d, int | np.integer) and d >= 1):
        raise ConfigError(f"the delay depth d must be an integer >= 1, got {d!r}.")
    if x.shape[1] - d + 1 < 3:
        raise ConfigError(f"a delay depth of {d} leaves too few snapshots of the {x.shape[1]}.")
    n = x.shape[0]
    emb = np.vstack([x[:, i : x.shape[1] - d + 1 + i] for i in range(d)])
    sigma = np.linalg.svd(emb[:, :-1], compute_uv=False)
    r = select_rank(sigma, rank)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # PyDMD's condition-number warning
        dmd = hankel_preprocessing(DMD(svd_rank=int(r), exact=True), d=int(d))
        dmd.fit(x)
    eigs = np.asarray(dmd.eigs)
    amps = np.asarray(dmd.amplitudes)
    table = modal_table(eigs, dt, amps)
    if reference_eigs is None:
        reference_eigs = fit_dmd(x, dt, rank=int(min(r, n))).eigs
    s_ref = continuous(np.asarray(reference_eigs), dt)
    dist = np.abs(table.s[:, None] - s_ref[None, :]) / np.maximum(np.abs(s_ref)[None, :], 1e-12)
    spurious = dist.min(axis=1) > tol if s_ref.size else np.ones(len(table), bool)
    return HankelDMDResult(
        rank=int(eigs.size),
        sigma=sigma,
        energy=np.cumsum(sigma**2) / np.sum(sigma**2),
        eigs=eigs,
        modes=np.asarray(dmd.modes),
        amplitudes=amps,
        table=table,
        dt=dt,
        d=int(d),
        spurious=spurious,
    )
