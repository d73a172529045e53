"""Pieces of the adaptive strong tracking Kalman filter (method.md §6, §7), batched.

* :func:`fading_factor` — strong tracking: V_k = (rho V_{k-1} + g g^T)/(1 + rho) (V_1 = g g^T),
  N_k = V_k - beta R - H Q H^T, M_k = H A P A^T H^T, lambda_k = clip(tr N_k / tr M_k, 1,
  lambda_max) (1 when tr M_k ~ 0); traces over the observed rows only.
* :func:`sage_husa_weight` — the constant alpha of the paper, or the classical
  d_k = (1 - b)/(1 - b^(k+1)), b = 1 - alpha, k counted from 1 at the first update.
* :func:`project_psd` — symmetrise and, where a matrix has an eigenvalue below the floor
  eps tr(M)/n, clip its eigenvalues to the floor (counted). A Cholesky test of M - floor I
  decides cheaply which matrices need it (exactly those with an eigenvalue below the floor).

The model-refresh statistic of §7 lives with the refresh policy
(:class:`workbench.models.source.ForecastMonitor`).
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dpotrf


def fading_factor(
    v_diag: np.ndarray,
    gamma: np.ndarray,
    obs: np.ndarray | None,
    first: bool,
    rho: np.ndarray,
    beta: np.ndarray,
    lam_max: np.ndarray,
    r_diag: np.ndarray,
    hqh_diag: np.ndarray,
    hapah_diag: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Strong-tracking fading factor (batched over the first axis).

    Only traces of V_k, N_k and M_k enter lambda_k, so the recursion is carried on the
    diagonal of V_k: diag V_k = (rho diag V_{k-1} + g^2)/(1 + rho) (g^2 at the first update),
    tr N_k = sum(diag V_k - beta diag R - diag H Q H^T), tr M_k = sum(diag H A P A^T H^T), all
    over the observed rows (missing rows keep their V entries and do not count).

    Parameters
    ----------
    v_diag : numpy.ndarray
        (B, q) diagonal of V_{k-1}.
    gamma : numpy.ndarray
        (B, q) innovations (0 on missing rows).
    obs : numpy.ndarray or None
        (B, q) bool, observed rows; None when every row is observed.
    first : bool
        First update (V_1 = g g^T).
    rho, beta, lam_max : numpy.ndarray
        (B,) forgetting factor in (0, 1], weakening factor >= 1, cap of lambda.
    r_diag, hqh_diag, hapah_diag : numpy.ndarray
        (B, q) diagonals of R_{k-1}, H Q_{k-1} H^T and H A P_{k-1} A^T H^T.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        diag V_k (B, q) and lambda_k (B,).
    """
    g2 = gamma * gamma
    v_new = g2 if first else (rho[:, None] * v_diag + g2) / (1.0 + rho[:, None])
    n_diag = v_new - beta[:, None] * r_diag - hqh_diag
    if obs is None:
        v = v_new
        tr_n = n_diag.sum(axis=1)
        tr_m = hapah_diag.sum(axis=1)
    else:
        v = np.where(obs, v_new, v_diag)
        tr_n = np.where(obs, n_diag, 0.0).sum(axis=1)
        tr_m = np.where(obs, hapah_diag, 0.0).sum(axis=1)
    ok = tr_m > 1e-300
    ratio = np.divide(tr_n, tr_m, out=np.ones_like(tr_n), where=ok)
    return v, np.minimum(np.maximum(ratio, 1.0), lam_max)


def sage_husa_weight(alpha: np.ndarray | float, k: np.ndarray, form: str) -> np.ndarray:
    """Weight of the Sage–Husa update: constant alpha, or d_k = (1 - b)/(1 - b^(k+1)).

    Parameters
    ----------
    alpha : float or numpy.ndarray
        Forgetting factor(s) in (0, 1), per run.
    k : numpy.ndarray
        Update counter per run, starting at 1 for the first update.
    form : {"constant", "classical"}
        Which weight.

    Returns
    -------
    numpy.ndarray
        Weight per run.
    """
    alpha = np.broadcast_to(np.asarray(alpha, float), np.shape(k))
    if form == "constant":
        return alpha.copy()
    b = 1.0 - alpha
    return (1.0 - b) / (1.0 - b ** (np.asarray(k, float) + 1.0))


def _above_floor(m: np.ndarray, floor: np.ndarray) -> np.ndarray:
    """Whether M - floor I is positive definite, per matrix of a stack of symmetric matrices.

    LAPACK's Cholesky (``dpotrf``, no exceptions) on a shifted copy. ``shifted[i].T`` is
    Fortran-ordered and, the stack being exactly symmetric, the same matrix, so LAPACK factors
    it in place without the copy it would make of a C-ordered matrix.
    """
    bsz, n = m.shape[0], m.shape[1]
    shifted = m.copy()
    shifted.reshape(bsz, n * n)[:, :: n + 1] -= floor[:, None]  # the diagonal
    fortran = shifted.transpose(0, 2, 1)
    ok = np.empty(bsz, bool)
    for i in range(bsz):
        ok[i] = dpotrf(fortran[i], lower=1, clean=0, overwrite_a=1)[1] == 0
    return ok


def project_psd(m: np.ndarray, eps: float | np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Symmetrise a stack of matrices and floor their eigenvalues at eps tr(M)/n.

    Parameters
    ----------
    m : numpy.ndarray
        (B, n, n) matrices.
    eps : float or numpy.ndarray
        Relative eigenvalue floor (one, or one per matrix).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The projected matrices and a (B,) bool mask of those that were changed.

    Notes
    -----
    A matrix is left alone when M - floor I is positive definite (a Cholesky test); otherwise
    its eigenvalues below the floor are raised to it, M = V max(L, floor) V^T. The test is
    exact for the projection: a matrix goes to the eigendecomposition only when it has an
    eigenvalue below the floor. The Sage–Husa estimates of Q and R (method.md §6) are often
    indefinite (their increments K g g^T K^T + P - A P A^T and g g^T - H P^- H^T are), so many
    steps of an adaptive filter take that path by design.
    """
    m = m + m.transpose(0, 2, 1)
    m *= 0.5
    n = m.shape[1]
    floor = np.maximum(eps * np.einsum("kii->k", m) / n, eps * 1e-12)
    bad = ~_above_floor(m, floor)
    if bad.any():
        every = bool(bad.all())
        lb, vb = np.linalg.eigh(m if every else m[bad])
        lb = np.maximum(lb, (floor if every else floor[bad])[:, None])
        mb = (vb * lb[:, None, :]) @ vb.transpose(0, 2, 1)
        mb = 0.5 * (mb + mb.transpose(0, 2, 1))  # exactly symmetric, as it is fed back
        if every:
            m = mb
        else:
            m[bad] = mb
    return m, bad
