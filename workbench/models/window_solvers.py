"""The batched solvers of the windowed identification (the W-DMD fast path).

:func:`identify_windows` identifies a stack of windows with batched linear algebra: the basis
U^ from X' X'^T, the regression X' Omega^+ by corrected semi-normal equations (Bjorck 1987)
with one refinement step where the Cholesky pivots call for it, and the exact minimum-norm SVD
solve for the windows whose Gram matrix is not safely positive definite. The module docstring
of :mod:`workbench.models.windowed` gives the accuracy and when each path is taken.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from workbench.errors import ConfigError

if TYPE_CHECKING:
    from workbench.models.window_config import WindowConfig

_PIVOT_RATIO = 1e5  # Cholesky pivot ratio above which a window takes the SVD path
_REFINE_RATIO = 30.0  # pivot ratio above which the semi-normal solution is refined once
_SMALL_BATCH = 24  # fewer windows than this: triangular inverses by LAPACK, not the row loop


def _lower_inverse(chol: np.ndarray) -> np.ndarray:
    """Inverse of a stack of lower-triangular matrices by vectorised forward substitution.

    Row i of L^-1 is -(L[i, :i] L^-1[:i, :i]) / L[i, i] left of the diagonal and 1 / L[i, i]
    on it (one batched row-times-matrix product per row). Below ``_SMALL_BATCH`` matrices, the
    row loop's fixed cost (a few numpy calls per row) outweighs LAPACK's per-matrix inverse,
    which is used instead.
    """
    k, q, _ = chol.shape
    if k < _SMALL_BATCH:
        return np.tril(np.linalg.inv(chol))
    inv = np.zeros_like(chol)
    rdiag = 1.0 / np.einsum("kii->ki", chol)
    inv[:, 0, 0] = rdiag[:, 0]
    for i in range(1, q):
        row = chol[:, i : i + 1, :i] @ inv[:, :i, :i]  # (k, 1, i)
        inv[:, i, :i] = row[:, 0] * -rdiag[:, i : i + 1]
        inv[:, i, i] = rdiag[:, i]
    return inv


def _theta_svd(omega: np.ndarray, xp: np.ndarray, ridge: float) -> np.ndarray:
    """Exact minimum-norm (or ridge) X' Omega^+ per window via the SVD: (K, n, q)."""
    uo, so, vto = np.linalg.svd(omega, full_matrices=False)
    if ridge > 0:
        filt = so / (so**2 + ridge)
    else:  # numpy.linalg.lstsq's cutoff: eps * max(M, N) * sigma_max
        cut = np.finfo(float).eps * max(omega.shape[1:]) * so[:, :1]
        filt = np.where(so > cut, 1.0 / np.where(so > cut, so, 1.0), 0.0)
    return ((xp @ vto.transpose(0, 2, 1)) * filt[:, None, :]) @ uo.transpose(0, 2, 1)


def _cholesky_ok(gs: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Batched Cholesky factors of ``gs`` and a mask of the windows whose factor exists.

    A window whose matrix is not numerically positive definite gets the identity (and
    ``False``); the others are untouched by its failure.
    """
    try:
        return np.linalg.cholesky(gs), np.ones(gs.shape[0], bool)
    except np.linalg.LinAlgError:
        pass
    ok = np.zeros(gs.shape[0], bool)
    chol = np.zeros_like(gs)
    for i in range(gs.shape[0]):
        try:
            chol[i] = np.linalg.cholesky(gs[i])
            ok[i] = True
        except np.linalg.LinAlgError:
            chol[i] = np.eye(gs.shape[1])
    return chol, ok


def _theta_csne(
    omega: np.ndarray, xp: np.ndarray, ridge: float, g: np.ndarray, c: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """X' Omega^+ by corrected semi-normal equations; returns theta and a per-window ok mask.

    ``g`` = Omega Omega^T and ``c`` = X' Omega^T are the blocks of the joint Gram matrix. With
    G = L L^T, theta = C L^-T L^-1. The Cholesky factor of the diagonally scaled D G D is D L,
    so its pivots (the conditioning test) are d_i L_ii without forming D G D; G^-1 itself is
    formed only for the windows that take the correction step.
    """
    q = g.shape[1]
    g = g + ridge * np.eye(q) if ridge > 0 else np.ascontiguousarray(g)
    c = np.ascontiguousarray(c)  # both are blocks of the joint Gram matrix: faster when copied
    d = 1.0 / np.sqrt(np.maximum(np.einsum("kii->ki", g), np.finfo(float).tiny))
    chol, ok = _cholesky_ok(g)
    piv = d * np.einsum("kii->ki", chol)
    ok &= piv.min(axis=1) * _PIVOT_RATIO > piv.max(axis=1)
    if not ok.all():
        chol = np.where(ok[:, None, None], chol, np.eye(q))
    linv = _lower_inverse(chol)
    theta = (c @ linv.transpose(0, 2, 1)) @ linv
    # One correction step (error ~ (cond^2 eps)^2 + cond eps) where the semi-normal solution
    # alone could lose more than ~1e-10 (pivot ratio > _REFINE_RATIO, i.e. cond(Omega) of
    # order 100 and above); well-conditioned windows are already exact to rounding.
    need = ok & (piv.max(axis=1) > _REFINE_RATIO * piv.min(axis=1))
    if ridge == 0 and need.any():
        idx = np.nonzero(need)[0]
        om_i, li = omega[idx], linv[idx]
        ginv = li.transpose(0, 2, 1) @ li  # G^-1
        theta[idx] += ((xp[idx] - theta[idx] @ om_i) @ om_i.transpose(0, 2, 1)) @ ginv
    return theta, ok


def identify_windows(omx: np.ndarray, cfg: WindowConfig, n: int) -> dict:
    """Identify K windows at once from their stacked matrices (the batched fast path).

    The basis U^ from the eigenvectors of X' X'^T; [A_ls B_ls] = X' Omega^+ by the corrected
    semi-normal equations, with the exact SVD solve for the windows they cannot take, or
    Proctor's DMDc truncated to p < n + m by a per-window SVD of Omega (module docstring of
    :mod:`workbench.models.windowed`); A = U^ A~ U^T, B = U^ B~.

    Parameters
    ----------
    omx : numpy.ndarray
        (K, q + n, L - 1) window matrices [X; U_kept; X'] (q = n + kept inputs).
    cfg : WindowConfig
        Rank, method, ridge and p.
    n : int
        State dimension.

    Returns
    -------
    dict of numpy.ndarray
        ``A`` (K, n, n), ``B`` (K, n, q - n), ``A_tilde``, ``B_tilde``, ``U_hat``, ``cond``
        (NaN: fast path, inf: SVD path, or cond(Omega) for truncated Proctor) and ``gap``
        (sigma_r / sigma_(r+1) of X').
    """
    r = cfg.rank
    q = omx.shape[1] - n
    omega, xp = omx[:, :q], omx[:, q:]
    gram = omx @ omx.transpose(0, 2, 1)  # one product: Omega Omega^T, X' Omega^T, X' X'^T
    lam, vec = np.linalg.eigh(gram[:, q:, q:])  # ascending
    u_hat = np.ascontiguousarray(vec[:, :, : n - r - 1 : -1] if r < n else vec[:, :, ::-1])
    sx = np.sqrt(np.maximum(lam[:, ::-1], 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        gap = sx[:, r - 1] / sx[:, r] if r < n else np.full(omx.shape[0], np.inf)
    if cfg.method == "proctor" and cfg.p is not None and int(cfg.p) < q:
        p = int(cfg.p)
        if p < r:
            raise ConfigError(f"p = {p} must be at least the rank {r}.")
        uo, so, vto = np.linalg.svd(omega, full_matrices=False)
        core = (u_hat.transpose(0, 2, 1) @ xp @ vto[:, :p].transpose(0, 2, 1)) / so[:, None, :p]
        a_t = core @ uo[:, :n, :p].transpose(0, 2, 1) @ u_hat
        b_t = core @ uo[:, n:, :p].transpose(0, 2, 1)
        cond = so[:, 0] / so[:, -1]
    else:
        theta, ok = _theta_csne(omega, xp, cfg.ridge, gram[:, :q, :q], gram[:, q:, :q])
        if not ok.all():
            theta[~ok] = _theta_svd(omega[~ok], xp[~ok], cfg.ridge)
        cond = np.where(ok, np.nan, np.inf)  # exact values on demand: WindowedDMDc.condition()
        t_red = u_hat.transpose(0, 2, 1) @ theta  # (K, r, q)
        a_t = t_red[:, :, :n] @ u_hat
        b_t = t_red[:, :, n:]
    a = u_hat @ a_t @ u_hat.transpose(0, 2, 1)
    b = u_hat @ b_t
    return {
        "A": a,
        "B": b,
        "A_tilde": a_t,
        "B_tilde": b_t,
        "U_hat": u_hat,
        "cond": cond,
        "gap": gap,
    }
