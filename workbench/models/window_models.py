"""The result of the windowed identification (W-DMD, method.md §5): :class:`WindowedModels`.

One model x_{k+1} = A_k x_k + B_k u_k per window, stacked along the first axis;
:meth:`WindowedModels.model` gives one window's :class:`~workbench.models.dmdc.DMDcModel`, the
one result type of every input-driven identification. The batched fast path
(:mod:`workbench.models.window_solvers`) fills every field; the noise-robust methods
(``config.fast`` False: ``bcls``, ``iv``, ``tls``, kinematic, stabilised) are identified here
window by window with :func:`workbench.models.robust.fit_robust` (:func:`robust_windows`) and
have no reduced coordinates (``A_tilde``, ``B_tilde``, ``U_hat`` None) and no
sigma_r / sigma_(r+1) or cond(Omega) (NaN); they record the eigenvalues the stabilisation moved
(``moved_eigs``, zero on the fast path).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import DataError
from workbench.models._checks import check_dt
from workbench.models.dmdc import DMDcModel
from workbench.models.robust import fit_robust
from workbench.models.window_config import WindowConfig


@dataclass(frozen=True)
class WindowedModels:
    """Models of a set of windows (first axis: window), x_{k+1} = A_k x_k + B_k u_k.

    Attributes
    ----------
    ends : numpy.ndarray
        (K,) index of each window's last snapshot (for a stack of separate windows,
        :func:`~workbench.models.windowed.identify_stack`, within the window: L - 1).
    A, B : numpy.ndarray
        (K, n, n) and (K, n, m) full-state models.
    A_tilde, B_tilde, U_hat : numpy.ndarray or None
        (K, r, r), (K, r, m), (K, n, r) reduced operators and bases; None for the noise-robust
        methods (``config.fast`` False), which have no reduced coordinates.
    dropped : numpy.ndarray
        (K, m) inputs dropped as constant.
    cond_omega : numpy.ndarray
        (K,) NaN where the fast path was safe (cond(Omega) below ~1e5; exact values from
        :meth:`~workbench.models.windowed.WindowedDMDc.condition`), inf where the window took
        the SVD path (or the condition number itself for truncated Proctor); NaN (not
        computed) for the robust methods.
    sigma_gap : numpy.ndarray
        (K,) sigma_r / sigma_(r+1) of X' (near 1: the rank-r subspace is ill defined); NaN (not
        computed) for the robust methods.
    moved_eigs : numpy.ndarray
        (K,) eigenvalues the stabilisation moved per window (zero without it).
    config : WindowConfig
    dt : float
    """

    ends: np.ndarray
    A: np.ndarray
    B: np.ndarray
    A_tilde: np.ndarray | None
    B_tilde: np.ndarray | None
    U_hat: np.ndarray | None
    dropped: np.ndarray
    cond_omega: np.ndarray
    sigma_gap: np.ndarray
    moved_eigs: np.ndarray
    config: WindowConfig
    dt: float

    def __len__(self) -> int:
        return int(self.ends.size)

    def model(self, i: int) -> DMDcModel:
        """The i-th window's model as a :class:`DMDcModel` (singular values not kept).

        A robust window's model equals :func:`~workbench.models.robust.fit_robust` on it (with
        the neutral fields of :class:`DMDcModel`); a fast window records ``p`` as configured
        (0: n + m) and cond(Omega) as in ``cond_omega``.
        """
        cfg = self.config
        reduced = self.U_hat is not None
        return DMDcModel(
            A=self.A[i],
            B=self.B[i],
            A_tilde=self.A_tilde[i] if reduced else None,
            B_tilde=self.B_tilde[i] if reduced else None,
            U_hat=self.U_hat[i] if reduced else None,
            rank=min(cfg.rank, self.A.shape[1]),
            method=cfg.method,
            p=(cfg.p or 0) if cfg.fast else None,
            ridge=cfg.ridge if cfg.fast else 0.0,
            dropped=self.dropped[i],
            cond_omega=float(self.cond_omega[i]),
            sigma_omega=np.array([]),
            sigma_xp=np.array([]),
            dt=self.dt,
            moved_eigs=int(self.moved_eigs[i]),
        )


def robust_extras(
    config: WindowConfig, k: int, n: int, r_diag: object, scale: object
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """The sensor noise variances and channel scales a robust method uses, as (k, n) rows.

    ``r_diag`` is used by ``bcls`` only and ``scale`` by the kinematic structure only; either
    is None where the method does not use it (and is then not checked).

    Parameters
    ----------
    config : WindowConfig
        Method and structure.
    k, n : int
        Number of windows and state dimension.
    r_diag, scale : array_like or None
        (n,) for every window or (k, n), one row per window.

    Returns
    -------
    (numpy.ndarray or None, numpy.ndarray or None)
        Read-only (k, n) views.
    """
    out = []
    for what, values, used in (
        ("r_diag", r_diag, config.method == "bcls"),
        ("scale", scale, config.kinematic),
    ):
        if values is None or not used:
            out.append(None)
            continue
        v = np.asarray(values, float)
        if v.shape not in ((n,), (k, n)):
            raise DataError(f"{what} has shape {v.shape}; expected ({n},) or ({k}, {n}).")
        out.append(np.broadcast_to(v, (k, n)))
    return out[0], out[1]


def robust_windows(
    x_windows: np.ndarray,
    u_windows: np.ndarray,
    config: WindowConfig,
    dt: float,
    which: np.ndarray,
    ends: np.ndarray,
    *,
    r_diag: np.ndarray | None = None,
    scale: np.ndarray | None = None,
) -> WindowedModels:
    """Identify windows with :func:`~workbench.models.robust.fit_robust` (robust methods).

    Parameters
    ----------
    x_windows : numpy.ndarray
        (J, n, L) snapshot windows (typically a strided view of a record).
    u_windows : numpy.ndarray
        (J, m, L - 1) input windows.
    config : WindowConfig
        Method, rank (projected when below n), ``iv_lags``, ``tlsq_rank``, ``kinematic``,
        ``stabilize``, ``const_tol``.
    dt : float
        Step, s.
    which : numpy.ndarray
        (K,) the windows to identify (indices into the first axis).
    ends : numpy.ndarray
        (K,) their end indices (recorded).
    r_diag, scale : numpy.ndarray, optional
        Sensor noise variances (``bcls``) and channel scales (``kinematic``, physical standard
        deviations): (n,) for every window or (K, n), one row per identified window (ignored
        where the method does not use them).

    Returns
    -------
    WindowedModels
        Without reduced coordinates (module docstring).
    """
    dt = check_dt(dt)
    k, n, m = len(which), x_windows.shape[1], u_windows.shape[1]
    rd, sc = robust_extras(config, k, n, r_diag, scale)
    a, b = np.empty((k, n, n)), np.empty((k, n, m))
    dropped, moved = np.zeros((k, m), bool), np.zeros(k, int)
    for i, j in enumerate(which):
        fit = fit_robust(
            x_windows[j],
            u_windows[j],
            method=config.method,
            dt=dt,
            r_diag=None if rd is None else rd[i],
            rank=config.rank if config.rank < n else None,
            iv_lags=config.iv_lags,
            tlsq_rank=config.tlsq_rank,
            kinematic=config.kinematic,
            scale=None if sc is None else sc[i],
            stabilize_rho=config.stabilize,
            const_tol=config.const_tol,
        )
        a[i], b[i], dropped[i], moved[i] = fit.A, fit.B, fit.dropped, fit.moved_eigs
    return WindowedModels(
        ends=np.asarray(ends, int),
        A=a,
        B=b,
        A_tilde=None,
        B_tilde=None,
        U_hat=None,
        dropped=dropped,
        cond_omega=np.full(k, np.nan),
        sigma_gap=np.full(k, np.nan),
        moved_eigs=moved,
        config=config,
        dt=dt,
    )
