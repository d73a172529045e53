"""Identification from noisy measurements: consistent and noise-robust DMDc variants.

Least squares on noisy states is biased (errors in variables): with x~ = x + v, v white with
covariance R, the regressor Gram matrix Omega~ Omega~^T / N tends to Omega Omega^T / N +
blkdiag(R, 0), which shrinks A towards zero. The estimators here correct or avoid that bias;
each returns the full-state (A, B) of x_{k+1} = A x_k + B u_k, optionally projected to rank r
like the W-DMD models (A = U^ U^T A U^ U^T, B = U^ U^T B with U^ the r leading left singular
vectors of X'~), optionally with the kinematic structure imposed and the spectrum stabilised.

* ``bcls`` — bias-compensated least squares (Stoica & Söderström 1982; Söderström 2007,
  "Errors-in-variables methods in system identification", Automatica 43): [A B] =
  X'~ Omega~^T (Omega~ Omega~^T - (N-1) blkdiag(R, 0))^-1 with the known sensor covariance R.
  The compensated Gram matrix is floored to stay positive definite.
* ``iv`` — instrumental variables (Söderström & Stoica 1983, "Instrumental variable methods for
  system identification"): lagged measurements x~_{k-d} (d = 1..``iv_lags``) and the inputs as
  instruments, which are uncorrelated with the white noise in the regression error; two-stage
  least squares when there are more instruments than regressors.
* ``tls`` — total-least-squares de-biased DMDc (Hemati, Rowley, Deem & Cattafesta 2017,
  "De-biasing the dynamic mode decomposition for applied Koopman spectral analysis of noisy
  datasets", TCFD 31): X~ and X'~ projected onto the dominant ``tlsq_rank``-dimensional
  subspace of [X~; X'~] (PyDMD's ``compute_tlsq``) before the regression. (PyDMD's ``DMDc``
  takes a ``tlsq_rank`` argument but does not apply it.)
* ``kinematic=True`` — known structure (any base method): the position rows are not identified
  but follow x_{k+1} = x_k + dt (v_k + v_{k+1})/2 (trapezoid) in physical units, mapped to the
  scaled coordinates with the channel scales; only the 8 rate rows are estimated.
* ``stabilize=rho`` — eigenvalues of A with |lambda| > rho are pulled radially to rho (real
  eigen-decomposition A = V Lambda V^-1 reassembled; recorded).

:func:`fit_robust` returns a :class:`~workbench.models.dmdc.DMDcModel`, the one result type of
every input-driven identification: ``method`` is the estimator's name, ``moved_eigs`` the
eigenvalues the stabilisation moved, ``dropped`` the constant inputs left out; a robust model
has no reduced coordinates (``A_tilde``, ``B_tilde``, ``U_hat`` and ``p`` are None), no ridge
(0), and its singular values and cond(Omega) are not computed (empty arrays, NaN). The W-DMD
identifies these methods window by window through the same function
(:class:`workbench.models.windowed.WindowedDMDc`).
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ConfigError, DataError
from workbench.models._checks import check_dt
from workbench.models.dmdc import DMDcModel, constant_inputs

ROBUST_METHODS = ("bcls", "iv", "tls")


def _project(theta: np.ndarray, xp: np.ndarray, rank: int | None) -> np.ndarray:
    n = xp.shape[0]
    if rank is None or rank >= n:
        return theta
    u_hat = np.linalg.svd(xp, full_matrices=False)[0][:, :rank]
    p = u_hat @ u_hat.T
    return np.hstack([p @ theta[:, :n] @ p, p @ theta[:, n:]])


def _bcls(xk, xp, u, r_diag):
    omega = np.vstack([xk, u])
    q = omega.shape[0]
    n = xk.shape[0]
    g = omega @ omega.T
    comp = np.zeros(q)
    comp[:n] = (xk.shape[1]) * r_diag
    gc = g - np.diag(comp)
    lam, vec = np.linalg.eigh(0.5 * (gc + gc.T))
    floor = 1e-6 * lam.max()
    if lam.min() < floor:  # finite-sample noise can make the compensated Gram indefinite
        gc = (vec * np.maximum(lam, floor)) @ vec.T
    return np.linalg.solve(gc, omega @ xp.T).T


def _iv(x, u, lags):
    n = x.shape[0]
    d = int(lags)
    if d < 1:
        raise ConfigError(f"iv_lags must be >= 1, got {lags!r}.")
    # regression at k = d .. N-2: x_{k+1} = [A B][x_k; u_k]; instruments [x_{k-1..k-d}; u_k]
    ks = np.arange(d, x.shape[1] - 1)
    omega = np.vstack([x[:, ks], u[:, ks]])
    xp = x[:, ks + 1]
    z = np.vstack([x[:, ks - j] for j in range(1, d + 1)] + [u[:, ks]])
    if z.shape[0] == omega.shape[0]:
        theta = np.linalg.solve((omega @ z.T).T, (xp @ z.T).T).T
    else:  # two-stage least squares
        zz = z @ z.T
        proj = np.linalg.solve(zz, z @ omega.T)  # Z^+ Omega^T pieces
        om_hat = (z.T @ proj).T  # fitted regressors
        theta = np.linalg.lstsq(om_hat.T, xp.T, rcond=None)[0].T
    return theta, n


def tlsq_project(xk: np.ndarray, xp: np.ndarray, tlsq_rank: int) -> tuple[np.ndarray, np.ndarray]:
    """PyDMD's ``compute_tlsq`` projection without its N x N matrix.

    Projects X and X' onto the ``tlsq_rank`` leading right singular vectors of [X; X'] as
    ``pydmd.utils.compute_tlsq`` does, but as (X V^T) V instead of X (V^T V), which for a
    24 000-snapshot window avoids a 4.6 GB intermediate (tested equal to PyDMD's).

    Parameters
    ----------
    xk, xp : numpy.ndarray
        (n, N) snapshot pairs.
    tlsq_rank : int
        Truncation rank (0: no projection).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        The projected pairs.
    """
    if tlsq_rank == 0:
        return xk, xp
    vt = np.linalg.svd(np.vstack([xk, xp]), full_matrices=False)[2][: int(tlsq_rank)]
    return (xk @ vt.T) @ vt, (xp @ vt.T) @ vt


def _tls(x, u, rank, tlsq_rank):
    # PyDMD's DMDc accepts tlsq_rank but does not apply it (its fit skips compute_tlsq); the
    # de-biasing projection is PyDMD's (tlsq_project), followed by the least-squares DMDc
    # regression of the projected pairs (Proctor's form at p = n + m equals it)
    xk, xp = tlsq_project(x[:, :-1], x[:, 1:], int(tlsq_rank))
    omega = np.vstack([np.real(xk), u])
    theta = np.linalg.lstsq(omega.T, np.real(xp).T, rcond=None)[0].T
    return _project(theta, np.real(xp), rank)


def stabilize(a: np.ndarray, rho: float) -> tuple[np.ndarray, int]:
    """Pull eigenvalues of A with modulus above ``rho`` radially back to ``rho``.

    Parameters
    ----------
    a : numpy.ndarray
        (n, n) transition matrix.
    rho : float
        Largest allowed spectral radius, in (0, 1].

    Returns
    -------
    (numpy.ndarray, int)
        The stabilised matrix and how many eigenvalues were moved.
    """
    lam, vec = np.linalg.eig(a)
    big = np.abs(lam) > rho
    if not big.any():
        return a, 0
    lam2 = np.where(big, lam * (rho / np.abs(lam)), lam)
    a2 = np.real(vec @ np.diag(lam2) @ np.linalg.inv(vec))
    return a2, int(big.sum())


def kinematic_rows(n: int, dt: float, scale: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Position-row structure in scaled coordinates: which rows, and the rate-to-position gain.

    Parameters
    ----------
    n : int
        State dimension (16: 8 positions then their 8 rates).
    dt : float
        Step, s.
    scale : numpy.ndarray
        (n,) channel standard deviations of the scaling (physical units).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Position row indices (8,) and the gains dt * sigma_rate / sigma_position (8,).
    """
    half = n // 2
    pos = np.arange(half)
    return pos, dt * scale[half:] / scale[:half]


def fit_robust(
    x: np.ndarray,
    u: np.ndarray,
    *,
    method: str,
    dt: float,
    r_diag: np.ndarray | None = None,
    rank: int | None = None,
    iv_lags: int = 2,
    tlsq_rank: int | None = None,
    kinematic: bool = False,
    scale: np.ndarray | None = None,
    stabilize_rho: float | None = None,
    const_tol: float = 1e-9,
) -> DMDcModel:
    """Identify x_{k+1} = A x_k + B u_k from a noisy record with a noise-robust estimator.

    Parameters
    ----------
    x : numpy.ndarray
        (n, N) noisy state record (scaled units).
    u : numpy.ndarray
        (m, N-1) inputs (noise-free).
    method : {"bcls", "iv", "tls", "ls"}
        Estimator (module docstring); ``ls`` is plain least squares, for comparison.
    dt : float
        Step, s.
    r_diag : numpy.ndarray, optional
        (n,) sensor noise variances (scaled units), needed by ``bcls``.
    rank : int, optional
        Project to rank r (default: none, full rank).
    iv_lags : int
        Number of lagged measurements used as instruments (``iv``).
    tlsq_rank : int, optional
        TLS truncation (``tls``; default n).
    kinematic : bool
        Impose the position-row kinematics; needs ``scale``.
    scale : numpy.ndarray, optional
        (n,) channel scales (physical std) for the kinematic rows.
    stabilize_rho : float, optional
        Stabilise the spectrum to this radius.
    const_tol : float
        Inputs whose spread is below ``const_tol`` of their magnitude are left out
        (:func:`~workbench.models.dmdc.constant_inputs`; their B columns are zero).

    Returns
    -------
    DMDcModel
        A (n, n), B (n, m), the estimator as ``method``, ``rank`` (n when not projected),
        ``dropped`` inputs and ``moved_eigs``; the fields that do not apply hold the neutral
        values of the module docstring.
    """
    dt = check_dt(dt)
    x = np.asarray(x, float)
    u = np.asarray(u, float)[:, : x.shape[1] - 1]
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(u))):
        raise DataError("the identification window contains non-finite values.")
    n = x.shape[0]
    keep = ~constant_inputs(u, const_tol)
    theta = _regression(x, u[keep], method, r_diag, rank, iv_lags, tlsq_rank)
    a, b_kept = theta[:, :n], theta[:, n:]
    b = np.zeros((n, u.shape[0]))
    b[:, keep] = b_kept
    if kinematic:
        if scale is None:
            raise ConfigError("the kinematic structure needs the channel scales.")
        _impose_kinematics(a, b, dt, np.asarray(scale, float))
    moved = 0
    if stabilize_rho is not None:
        a, moved = stabilize(a, float(stabilize_rho))
    r = int(rank) if rank is not None and rank < n else n
    return _model(a, b, method, r, ~keep, dt, moved)


def _model(a, b, method: str, rank: int, dropped, dt: float, moved: int) -> DMDcModel:
    """The robust fit as a DMDcModel, with the neutral fields of the module docstring."""
    nothing = np.array([])
    return DMDcModel(
        A=a,
        B=b,
        A_tilde=None,
        B_tilde=None,
        U_hat=None,
        rank=rank,
        method=method,
        p=None,
        ridge=0.0,
        dropped=dropped,
        cond_omega=float("nan"),
        sigma_omega=nothing,
        sigma_xp=nothing.copy(),
        dt=dt,
        moved_eigs=moved,
    )


def _regression(x, uk, method: str, r_diag, rank, iv_lags: int, tlsq_rank) -> np.ndarray:
    """[A B] of the kept inputs by the chosen estimator, projected to ``rank``."""
    n = x.shape[0]
    xk, xp = x[:, :-1], x[:, 1:]
    if method == "ls":
        theta = np.linalg.lstsq(np.vstack([xk, uk]).T, xp.T, rcond=None)[0].T
    elif method == "bcls":
        if r_diag is None:
            raise ConfigError("bcls needs the sensor noise variances r_diag.")
        theta = _bcls(xk, xp, uk, np.asarray(r_diag, float))
    elif method == "iv":
        theta, _ = _iv(x, uk, iv_lags)
    elif method == "tls":
        theta = _tls(x, uk, rank if rank is not None else n, tlsq_rank or n)
    else:
        raise ConfigError(
            f"unknown identification method {method!r}; expected ls, {', '.join(ROBUST_METHODS)}."
        )
    if method != "tls":  # (tls projects inside, on its de-biased X')
        theta = _project(theta, xp, rank)
    return theta


def _impose_kinematics(a: np.ndarray, b: np.ndarray, dt: float, scale: np.ndarray) -> None:
    """Position rows of A and B (in place) follow the trapezoid rule of their rates."""
    n = a.shape[0]
    pos, gain = kinematic_rows(n, dt, scale)
    half = n // 2
    a[pos] = 0.0
    b[pos] = 0.0
    for i, g in zip(pos, gain, strict=True):
        a[i, i] = 1.0
        a[i, half + i] += 0.5 * g
        a[i] += 0.5 * g * a[half + i]  # trapezoid: + dt/2 * (A_v x_k) for the next rate
        b[i] += 0.5 * g * b[half + i]
