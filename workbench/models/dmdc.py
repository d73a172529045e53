"""DMD with control: identification of x_{k+1} = A x_k + B u_k (method.md §4).

Two estimators on Omega = [X; U] ((n+m) x (N-1)) and X' = [x_2 .. x_N]:

* ``"ls"`` — least squares [A_ls B_ls] = X' Omega^+ (minimum-norm ``numpy.linalg.lstsq``), or
  ridge X' Omega^T (Omega Omega^T + mu I)^-1; for r < n projected onto the r leading left
  singular vectors U^ of X': A = U^ U^T A_ls U^ U^T, B = U^ U^T B_ls (A~ = U^T A_ls U^,
  B~ = U^T B_ls).
* ``"proctor"`` — DMDc of Proctor, Brunton & Kutz (2016), computed by PyDMD's ``DMDc``:
  Omega = U~ S~ V~* truncated to p (default n + m), U~ = [U~1; U~2]; X' = U^ S^ V^* to r;
  A~ = U^* X' V~ S~^-1 U~1* U^, B~ = U^* X' V~ S~^-1 U~2*; full-state lift A = U^ A~ U^*,
  B = U^ B~ (a rank-r operator consistent with z = U^* x).

An input that is constant over the record (e.g. steady wind) makes Omega rank deficient: it is
detected (spread below ``const_tol`` of its magnitude), dropped from the regression, and its
column of B (and B~) set to zero; ``DMDcModel.dropped`` records it.

:class:`DMDcModel` is the one result type of every input-driven identification: this module's
:func:`fit_dmdc`, the noise-robust :func:`workbench.models.robust.fit_robust` (``bcls``, ``iv``,
``tls``, with the kinematic structure and the stabilisation) and each window of the W-DMD
(:meth:`workbench.models.windowed.WindowedModels.model`). It satisfies
:class:`workbench.models.linear.LinearModel`; the multi-step forecast from any initial state
with any future input (:func:`workbench.models.linear.predict`) and the one-step residuals
(:func:`workbench.models.linear.residuals`) are written there once for every model, filling
PyDMD's gaps (its ``reconstructed_data`` cannot forecast from a new state or with new inputs).
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass

import numpy as np

from workbench.errors import ConfigError, DataError
from workbench.models._checks import as_snapshots, check_dt, check_inputs, check_rank

METHODS = ("ls", "proctor")


@dataclass(frozen=True)
class DMDcModel:
    """An identified linear model x_{k+1} = A x_k + B u_k (method.md §4).

    The fields that an estimator does not produce hold documented neutral values: the
    noise-robust models of :func:`~workbench.models.robust.fit_robust` have no reduced
    coordinates (``A_tilde``, ``B_tilde``, ``U_hat`` are None: a kinematic or stabilised A is
    not of the form U^ A~ U^T), ``p`` None, ``ridge`` 0, ``cond_omega`` NaN and empty
    singular values; the W-DMD windows (:meth:`~workbench.models.windowed.WindowedModels.model`)
    keep no singular values either.

    Attributes
    ----------
    A : numpy.ndarray
        (n, n) full-state transition matrix (rank r).
    B : numpy.ndarray
        (n, m) input matrix (zero columns for dropped inputs).
    A_tilde, B_tilde : numpy.ndarray or None
        Reduced operators in the coordinates z = U_hat^T x, (r, r) and (r, m); None for the
        noise-robust estimators.
    U_hat : numpy.ndarray or None
        (n, r) orthonormal basis (leading left singular vectors of X'); None for the
        noise-robust estimators.
    rank : int
        r (n when a noise-robust model is not projected).
    method : str
        The estimator: ``"ls"`` or ``"proctor"`` (:func:`fit_dmdc`), ``"bcls"``, ``"iv"``,
        ``"tls"`` or ``"ls"`` (:func:`~workbench.models.robust.fit_robust`).
    p : int or None
        Truncation of Omega (Proctor) or its numerical rank (least squares); 0 where a W-DMD
        window does not record it, None for the noise-robust estimators.
    ridge : float
        Ridge parameter mu (least squares; 0 otherwise).
    dropped : numpy.ndarray
        (m,) bool, inputs dropped as constant.
    cond_omega : float
        Condition number of the Omega actually regressed on (NaN: not computed).
    sigma_omega, sigma_xp : numpy.ndarray
        Singular values of Omega and of X' (empty: not computed).
    dt : float
        Sampling interval, s.
    moved_eigs : int
        Eigenvalues the stabilisation pulled back inside its radius (0 without it).
    """

    A: np.ndarray
    B: np.ndarray
    A_tilde: np.ndarray | None
    B_tilde: np.ndarray | None
    U_hat: np.ndarray | None
    rank: int
    method: str
    p: int | None
    ridge: float
    dropped: np.ndarray
    cond_omega: float
    sigma_omega: np.ndarray
    sigma_xp: np.ndarray
    dt: float
    moved_eigs: int = 0

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B.shape[1]


def constant_inputs(u: np.ndarray, const_tol: float = 1e-9) -> np.ndarray:
    """Flag input rows that are constant over the record (or over each window of a stack).

    Parameters
    ----------
    u : numpy.ndarray
        (m, N) inputs, or (..., m, N) stacks of them (e.g. (K, m, L - 1) windows).
    const_tol : float
        A row is constant when its spread is below ``const_tol`` times its magnitude (at least 1).

    Returns
    -------
    numpy.ndarray
        (m,) bool, or (..., m) for a stack.
    """
    u = np.atleast_2d(u)
    if u.shape[-1] == 0:
        return np.zeros(u.shape[:-1], bool)
    spread = u.max(axis=-1) - u.min(axis=-1)
    scale = np.maximum(1.0, np.abs(u).max(axis=-1))
    return spread <= const_tol * scale


def _basis(xp: np.ndarray, r: int) -> tuple[np.ndarray, np.ndarray]:
    uu, s, _ = np.linalg.svd(xp, full_matrices=False)
    return uu[:, :r], s


def fit_dmdc(
    snapshots: np.ndarray,
    inputs: np.ndarray,
    *,
    rank: int | float,
    dt: float,
    method: str = "ls",
    ridge: float = 0.0,
    p: int | None = None,
    const_tol: float = 1e-9,
) -> DMDcModel:
    """Identify (A, B) from a record (method.md §4).

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) states x_1 .. x_N as columns.
    inputs : numpy.ndarray
        (m, N-1) inputs u_1 .. u_(N-1) (an (m, N) array is accepted; its last column is unused).
    rank : int or float
        r in [1, n], or an energy fraction in (0, 1) of the singular values of X'.
    dt : float
        Sampling interval, s (recorded; the model is discrete).
    method : {"ls", "proctor"}
        Estimator (module docstring).
    ridge : float
        Ridge parameter mu >= 0 (``"ls"`` only).
    p : int, optional
        Truncation of Omega for ``"proctor"`` (default n + m, i.e. none); must be >= rank.
    const_tol : float
        Relative spread below which an input counts as constant and is dropped.

    Returns
    -------
    DMDcModel

    Raises
    ------
    ConfigError
        Unknown method, bad rank/ridge/p.
    DataError
        Non-finite data, shape mismatch, too few snapshots for the regression.
    """
    x, u, dt = _checked(snapshots, inputs, dt, method, ridge)
    n = x.shape[0]
    xp = x[:, 1:]
    dropped = constant_inputs(u, const_tol)
    keep = ~dropped
    omega = _regressors(x, u, keep)
    r_req = check_rank(rank, n)
    sig_xp = np.linalg.svd(xp, compute_uv=False)
    r = _model_rank(r_req, sig_xp, n)
    u_hat, _ = _basis(xp, r)
    u_o, s_o, vt_o = np.linalg.svd(omega, full_matrices=False)
    cond = float(s_o[0] / s_o[-1]) if s_o[-1] > 0 else float("inf")
    if method == "ls":
        a_t, b_t, p_used = _fit_ls(omega, xp, u_hat, s_o, ridge)
    else:
        u_hat, a_t, b_t, p_used = _fit_proctor(x, u[keep], r, s_o, p, ridge)
    return DMDcModel(
        A=u_hat @ a_t @ u_hat.T,
        B=_input_columns(u_hat @ b_t, keep),
        A_tilde=a_t,
        B_tilde=_input_columns(b_t, keep),
        U_hat=u_hat,
        rank=r,
        method=method,
        p=p_used,
        ridge=float(ridge),
        dropped=dropped,
        cond_omega=cond,
        sigma_omega=s_o,
        sigma_xp=sig_xp,
        dt=dt,
    )


def _checked(snapshots, inputs, dt, method: str, ridge: float) -> tuple:
    """The method and ridge checked, the snapshots (n, N), inputs (m, N - 1) and step."""
    if method not in METHODS:
        raise ConfigError(f"unknown DMDc method {method!r}; expected one of {', '.join(METHODS)}.")
    x = as_snapshots(snapshots, min_cols=3)
    dt = check_dt(dt)
    u = check_inputs(x, inputs)
    if not (ridge >= 0 and np.isfinite(ridge)):
        raise ConfigError(f"ridge must be a non-negative number, got {ridge!r}.")
    return x, u, dt


def _input_columns(b_kept: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """B with zero columns for the dropped inputs."""
    b = np.zeros((b_kept.shape[0], keep.size))
    b[:, keep] = b_kept
    return b


def _regressors(x: np.ndarray, u: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Omega = [X; U_kept], checked to have at least as many snapshot pairs as rows."""
    xk = x[:, :-1]
    omega = np.vstack([xk, u[keep]])
    q = omega.shape[0]
    if xk.shape[1] < q:
        raise DataError(
            f"{xk.shape[1]} snapshot pairs cannot identify {q} regressors "
            f"({x.shape[0]} states + {int(keep.sum())} inputs); use a longer window."
        )
    return omega


def _model_rank(r_req: int | float, sig_xp: np.ndarray, n: int) -> int:
    """The rank r: as requested, or the fewest singular values of X' holding an energy share."""
    if isinstance(r_req, float):
        energy = np.cumsum(sig_xp**2) / np.sum(sig_xp**2)
        return int(min(np.searchsorted(energy, r_req) + 1, n))
    return r_req


def _fit_ls(
    omega: np.ndarray, xp: np.ndarray, u_hat: np.ndarray, s_o: np.ndarray, ridge: float
) -> tuple[np.ndarray, np.ndarray, int]:
    """Projected (ridge) least squares: A~ = U^T A_ls U^, B~ = U^T B_ls, and rank(Omega)."""
    n, q = xp.shape[0], omega.shape[0]
    if ridge > 0:
        g = omega @ omega.T + ridge * np.eye(q)
        theta = np.linalg.solve(g, omega @ xp.T).T
    else:
        theta = np.linalg.lstsq(omega.T, xp.T, rcond=None)[0].T
    a_ls, b_ls = theta[:, :n], theta[:, n:]
    a_t = u_hat.T @ a_ls @ u_hat
    b_t = u_hat.T @ b_ls
    p_used = int(np.sum(s_o > s_o[0] * max(omega.shape) * np.finfo(float).eps))
    return a_t, b_t, p_used


def _fit_proctor(
    x: np.ndarray, u_kept: np.ndarray, r: int, s_o: np.ndarray, p: int | None, ridge: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, int]:
    """Proctor's DMDc by PyDMD: the basis U^, A~, B~ and the truncation p of Omega."""
    if ridge:
        raise ConfigError("ridge applies to method 'ls' only.")
    q = x.shape[0] + u_kept.shape[0]
    p_used = q if p is None else int(p)
    if not (r <= p_used <= q):
        raise ConfigError(f"p = {p_used} must be between the rank {r} and n + m = {q}.")
    if s_o[p_used - 1] <= 0:
        raise DataError(
            "the regressor matrix Omega is rank deficient at the requested p; "
            "lower p or drop constant inputs."
        )
    # PyDMD's DMDc is the implementation (the fast windowed path re-implements the same
    # formulas and is tested against it); we add the dropped inputs and the full-state lift.
    from pydmd import DMDc

    ref = DMDc(svd_rank=int(r), svd_rank_omega=int(p_used) if p_used < q else -1)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # PyDMD's condition-number warning
        ref.fit(x, u_kept)
    u_hat = np.real(np.asarray(ref.basis))
    a_t = np.real(np.asarray(ref.operator.as_numpy_array))
    b_t = u_hat.T @ np.real(np.asarray(ref.B))
    return u_hat, a_t, b_t, p_used
