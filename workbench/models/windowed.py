"""Windowed DMD with control (W-DMD, method.md §5): a sequence of models (A_k, B_k).

A window holds L snapshots (L - 1 pairs) and ends at snapshot index e; the model identified on
it may be used from step e + 1 on, so the prior x^-_k = A x^_{k-1} + B u_{k-1} at step k uses a
model whose window ends at k - 1 or earlier (causal; the "DMD prior" has never seen y_k).
Windows may reach back before an analysis segment into the record's history.

**Fast and exact.** All windows are identified at once with batched linear algebra on strided
views of the record (no incremental updates, so no error accumulates along the record):

* the regression [A_ls B_ls] = X' Omega^+ by the *corrected semi-normal equations* (Bjorck
  1987): with the diagonally scaled Gram matrix G = D Omega Omega^T D, theta_0 = X' Omega^T D
  G^-1 D, then, where the Cholesky pivots of G show cond(Omega) of order 100 or more, one
  refinement step theta += (X' - theta Omega) Omega^T D G^-1 D. One batched
  Cholesky/inverse of the (n+m) x (n+m) Gram matrices and a few batched products replace a
  per-window SVD; the refinement makes the result as accurate as a QR/SVD solve for
  cond(Omega) up to about 1e6 (tests: agreement with per-window ``numpy.linalg.lstsq`` to
  1e-8 where cond(Omega) <= 1e4);
* windows whose scaled Gram matrix is not safely positive definite (Cholesky pivot ratio above
  ``1e5``, i.e. cond(Omega) of order 1e5 and more — e.g. clean-state windows, where the 16
  smooth channels are nearly collinear over 2.5 s) take the exact minimum-norm SVD path
  (``lstsq``'s cutoff), slower but as a per-window ``lstsq``;
* the basis U^ (leading left singular vectors of X') from the eigenvectors of X' X'^T;
* with the default p = n + m, Proctor's DMDc equals the projected least squares
  (U^* X' V~ S~^-1 U~^* = U^* X' Omega^+), so both methods share that path; a truncated p < n + m
  uses a per-window SVD of Omega;
* chunks of windows run on a thread pool (numpy's LAPACK calls release the GIL); BLAS is held
  at one thread while the W-DMD solves (``BLAS_THREADS``; docs/performance.md).

Windows in which an input is constant are grouped and solved without that input (its B column
is zero, recorded in ``dropped``).

When a filter takes a new model (``every``, ``every_n``, ``threshold``, ``never``) is decided by
:class:`workbench.models.source.RefreshPolicy`; :mod:`workbench.models.windowed_source` serves
the windows' models to the filters.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import asdict, dataclass

import numpy as np
import threadpoolctl
from numpy.lib.stride_tricks import sliding_window_view

from workbench.errors import ConfigError, DataError
from workbench.models._checks import as_snapshots, check_dt, check_rank
from workbench.models.dmdc import METHODS, DMDcModel, check_inputs

REFRESH = ("every", "every_n", "threshold", "never")
SOURCES = ("measurement", "estimate", "truth")


@dataclass(frozen=True)
class WindowConfig:
    """Settings of the windowed identification.

    Parameters
    ----------
    length : int
        Window length L in snapshots (L - 1 snapshot pairs); default 100 (2.5 s at 40 Hz).
    step : int
        Spacing of consecutive windows, snapshots (default 1).
    rank : int
        Model rank r (fixed; default 6, the paper's).
    method : {"ls", "proctor"}
        Estimator (:mod:`workbench.models.dmdc`).
    ridge : float
        Ridge parameter for ``"ls"``.
    p : int, optional
        Truncation of Omega for ``"proctor"`` (default n + m).
    refresh : {"every", "every_n", "threshold", "never"}
        When a new model replaces the one in force (``never``: the model identified on the
        window before the filter starts is kept throughout — a fixed (A, B), the paper's
        §4.1.3 DMDc).
    every_n : int
        Refresh interval for ``"every_n"``, steps.
    source : {"measurement", "estimate", "truth"}
        What the windows are built from (recorded with every result; ``truth`` is the paper's
        optimistic protocol).
    const_tol : float
        Relative spread below which an input counts as constant in a window.
    iv_lags : int
        Lagged measurements used as instruments (``method="iv"``).
    tlsq_rank : int, optional
        Total-least-squares truncation (``method="tls"``; default n).
    kinematic : bool
        Impose the position-row kinematics (:mod:`workbench.models.robust`).
    stabilize : float, optional
        Pull eigenvalues of each A outside this radius back onto it.
    delays : int
        Delay embedding depth d (Hankel W-DMD, method.md §3): the model state is
        [x_k; x_(k-1); ...; x_(k-d+1)] (16 d channels) and the filter estimates that embedded
        state (its first 16 components are reported). 1: no embedding (the paper's).
    control : bool
        Identify with the inputs (DMD with control, default); False gives plain DMD,
        x_(k+1) = A x_k: the inputs are withheld from the regression and B is zero.
    input_lags : tuple of int
        Delays (steps) of the inputs used as regressors: u_k, u_(k-d1), ... The wave
        excitation of the hull is not a static function of the elevation at the origin (it
        has frequency-dependent magnitude and phase), so a few delayed elevations let the
        linear model represent it (an FIR input filter). Default (0,): the paper's u_k only.

    Notes
    -----
    ``ls`` and ``proctor`` without ``kinematic``/``stabilize`` use the batched fast path of
    :class:`WindowedDMDc`; the noise-robust methods (``bcls``, ``iv``, ``tls``) are identified
    window by window with :func:`workbench.models.robust.fit_robust`, typically on long windows
    refreshed every few seconds.
    """

    length: int = 100
    step: int = 1
    rank: int = 6
    method: str = "ls"
    ridge: float = 0.0
    p: int | None = None
    refresh: str = "every"
    every_n: int = 40
    source: str = "measurement"
    const_tol: float = 1e-9
    iv_lags: int = 2
    tlsq_rank: int | None = None
    kinematic: bool = False
    stabilize: float | None = None
    input_lags: tuple[int, ...] = (0,)
    control: bool = True
    delays: int = 1

    @property
    def fast(self) -> bool:
        """Whether the batched fast path applies (ls/proctor, no kinematic/stabilisation)."""
        return self.method in METHODS and not self.kinematic and self.stabilize is None

    def __post_init__(self) -> None:
        from workbench.models.robust import ROBUST_METHODS

        if self.method not in METHODS + ROBUST_METHODS:
            raise ConfigError(
                f"unknown identification method {self.method!r}; expected one of "
                f"{', '.join(METHODS + ROBUST_METHODS)}."
            )
        if self.stabilize is not None and not (0 < self.stabilize <= 1):
            raise ConfigError(f"stabilize must be in (0, 1], got {self.stabilize!r}.")
        if not self.input_lags or min(self.input_lags) < 0 or self.input_lags[0] != 0:
            raise ConfigError(
                f"input_lags must start with 0 and be non-negative, got {self.input_lags!r}."
            )
        if not isinstance(self.delays, int | np.integer) or self.delays < 1:
            raise ConfigError(f"delays must be an integer >= 1, got {self.delays!r}.")
        if self.iv_lags < 1:
            raise ConfigError(f"iv_lags must be >= 1, got {self.iv_lags!r}.")
        if self.refresh not in REFRESH:
            raise ConfigError(
                f"unknown refresh policy {self.refresh!r}; expected one of {', '.join(REFRESH)}."
            )
        if self.source not in SOURCES:
            raise ConfigError(
                f"unknown identification source {self.source!r}; expected one of "
                f"{', '.join(SOURCES)}."
            )
        if (
            not isinstance(self.rank, int | np.integer)
            or isinstance(self.rank, bool)
            or self.rank < 1
        ):
            raise ConfigError(f"the W-DMD rank must be an integer >= 1, got {self.rank!r}.")
        if not isinstance(self.length, int | np.integer) or self.length <= self.rank:
            raise ConfigError(
                f"the window length ({self.length!r} snapshots) must be an integer "
                f"larger than the rank ({self.rank})."
            )
        if self.step < 1 or self.every_n < 1:
            raise ConfigError("step and every_n must be positive integers.")
        if not (self.ridge >= 0):
            raise ConfigError(f"ridge must be non-negative, got {self.ridge!r}.")

    def to_dict(self) -> dict:
        """Plain-dict form (provenance)."""
        return asdict(self)


@dataclass(frozen=True)
class WindowedModels:
    """Models of a set of windows (first axis: window).

    Attributes
    ----------
    ends : numpy.ndarray
        (K,) index of each window's last snapshot.
    A, B : numpy.ndarray
        (K, n, n) and (K, n, m) full-state models.
    A_tilde, B_tilde, U_hat : numpy.ndarray
        (K, r, r), (K, r, m), (K, n, r) reduced operators and bases.
    dropped : numpy.ndarray
        (K, m) inputs dropped as constant.
    cond_omega : numpy.ndarray
        (K,) NaN where the fast path was safe (cond(Omega) below ~1e5; exact values from
        :meth:`WindowedDMDc.condition`), inf where the window took the SVD path (or the
        condition number itself for truncated Proctor).
    sigma_gap : numpy.ndarray
        (K,) sigma_r / sigma_(r+1) of X' (near 1: the rank-r subspace is ill defined).
    config : WindowConfig
    dt : float
    """

    ends: np.ndarray
    A: np.ndarray
    B: np.ndarray
    A_tilde: np.ndarray
    B_tilde: np.ndarray
    U_hat: np.ndarray
    dropped: np.ndarray
    cond_omega: np.ndarray
    sigma_gap: np.ndarray
    config: WindowConfig
    dt: float

    def __len__(self) -> int:
        return int(self.ends.size)

    def model(self, i: int) -> DMDcModel:
        """The i-th window's model as a :class:`DMDcModel` (singular values not kept)."""
        return DMDcModel(
            A=self.A[i],
            B=self.B[i],
            A_tilde=self.A_tilde[i],
            B_tilde=self.B_tilde[i],
            U_hat=self.U_hat[i],
            rank=self.config.rank,
            method=self.config.method,
            p=self.config.p or 0,
            ridge=self.config.ridge,
            dropped=self.dropped[i],
            cond_omega=float(self.cond_omega[i]),
            sigma_omega=np.array([]),
            sigma_xp=np.array([]),
            dt=self.dt,
        )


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


def _solve_batch(omx: np.ndarray, cfg: WindowConfig, n: int) -> dict:
    """Identify K windows at once from the stacked window matrices [X; U_kept; X'] (K, q+n, L-1).

    BLAS is held at :data:`BLAS_THREADS` threads meanwhile.
    """
    with _blas_limited():
        return _identify_windows(omx, cfg, n)


def _identify_windows(omx: np.ndarray, cfg: WindowConfig, n: int) -> dict:
    """The body of :func:`_solve_batch`."""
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


BLAS_THREADS: int | None = 1
"""BLAS threads while the W-DMD solves (None: leave the BLAS libraries as found).

The W-DMD multiplies and factorises small matrices (a few dozen rows), where a multi-threaded
BLAS gains nothing on an idle machine and loses badly on a busy one: a BLAS call split across
threads waits for its slowest thread, and a pre-empted thread holds it up for a time slice
(docs/performance.md has the measurements). BLAS has one setting per library, so the limit
holds for the whole process while a solve runs; it is reference-counted, so nested and
concurrent solves share one limit and the setting found is restored when the last one ends.
"""

_limit_lock = threading.Lock()
_limit_state: dict = {"depth": 0, "changed": []}


@functools.cache
def _blas_libraries() -> tuple:
    """The BLAS libraries' controllers (threadpoolctl; the search, ~3 ms, runs once)."""
    libs = threadpoolctl.ThreadpoolController().lib_controllers
    return tuple(lib for lib in libs if lib.user_api == "blas")


@contextlib.contextmanager
def _blas_limited() -> Iterator[None]:
    """Hold every BLAS library at :data:`BLAS_THREADS` threads at most (None: no change).

    Only libraries above the limit are changed, and restored when the outermost solve ends
    (about 10 us per library changed; reading the settings alone costs a few us).
    """
    if BLAS_THREADS is None:
        yield
        return
    with _limit_lock:
        if _limit_state["depth"] == 0:
            found = [(lib, lib.get_num_threads()) for lib in _blas_libraries()]
            _limit_state["changed"] = [(lib, k) for lib, k in found if k and k > BLAS_THREADS]
            for lib, _ in _limit_state["changed"]:
                lib.set_num_threads(BLAS_THREADS)
        _limit_state["depth"] += 1
    try:
        yield
    finally:
        with _limit_lock:
            _limit_state["depth"] -= 1
            if _limit_state["depth"] == 0:
                for lib, k in _limit_state["changed"]:
                    lib.set_num_threads(k)
                _limit_state["changed"] = []


def _threaded(
    fn, arrays: list[np.ndarray], cfg: WindowConfig, workers: int, n: int, chunk: int = 256
) -> dict:
    """Run ``fn`` on cache-sized chunks of windows on a thread pool; gather the results.

    Each chunk's results are written into arrays for all windows (allocated when the first
    chunk is done). BLAS is held at :data:`BLAS_THREADS` threads throughout (by default
    one: each pool thread runs single-threaded BLAS).
    """
    k = arrays[0].shape[0]
    bounds = list(range(0, k, chunk)) + [k]
    pieces = list(zip(bounds[:-1], bounds[1:], strict=True))
    out: dict[str, np.ndarray] = {}
    lock = threading.Lock()

    def run(ab: tuple[int, int]) -> None:
        part = fn(*(a[ab[0] : ab[1]] for a in arrays), cfg, n)
        with lock:
            if not out:
                out.update({key: np.empty((k, *v.shape[1:]), v.dtype) for key, v in part.items()})
        for key, val in part.items():
            out[key][ab[0] : ab[1]] = val

    with _blas_limited():
        if workers <= 1 or len(pieces) == 1:
            for ab in pieces:
                run(ab)
        else:
            with ThreadPoolExecutor(workers) as ex:
                list(ex.map(run, pieces))
    return out


def _default_workers(workers: object) -> int:
    """Pool size: ``workers`` if given (an integer >= 1), else the usable cores, at most 4."""
    if workers is None:
        if hasattr(os, "sched_getaffinity"):
            return min(4, len(os.sched_getaffinity(0)))
        return min(4, os.cpu_count() or 1)
    if isinstance(workers, bool) or not isinstance(workers, int | np.integer) or workers < 1:
        raise ConfigError(f"workers must be an integer >= 1, got {workers!r}.")
    return int(workers)


class WindowedDMDc:
    """Windowed identification over one record.

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) record, states as rows (any scaling; method.md z-scores first).
    inputs : numpy.ndarray
        (m, N-1) or (m, N) inputs.
    config : WindowConfig
        Window settings.
    dt : float
        Sampling interval, s.
    workers : int, optional
        Threads for the batched solve (default: the usable cores, at most 4); BLAS is
        held at :data:`BLAS_THREADS` threads while they run.
    """

    def __init__(
        self,
        snapshots: np.ndarray,
        inputs: np.ndarray,
        config: WindowConfig,
        dt: float,
        workers: int | None = None,
    ) -> None:
        # row-major copies: the window views and the per-window input ranges then run along
        # contiguous memory (a transposed record made the constant-input test ~10 us/window)
        self.x = np.ascontiguousarray(as_snapshots(snapshots))
        self.u = np.ascontiguousarray(check_inputs(self.x, inputs))
        if not config.fast:
            raise ConfigError(
                f"the batched W-DMD handles ls/proctor without kinematic or "
                f"stabilize; {config.method!r} is identified window by window "
                "(workbench.models.robust.fit_robust)."
            )
        self.cfg = config
        self.dt = check_dt(dt)
        self.workers = _default_workers(workers)
        n, big_n = self.x.shape
        check_rank(config.rank, n)
        if config.length > big_n:
            raise ConfigError(
                f"the window length {config.length} is longer than the record ({big_n} snapshots)."
            )
        q = n + self.u.shape[0]
        if config.length - 1 < q and config.method == "proctor" and config.p is None:
            raise ConfigError(
                f"a window of {config.length} snapshots has fewer pairs than the "
                f"{q} regressors; use a longer window or a smaller p."
            )

    @property
    def first_end(self) -> int:
        """Index of the last snapshot of the earliest possible window."""
        return self.cfg.length - 1

    def ends(self, first: int | None = None, last: int | None = None) -> np.ndarray:
        """Window ends every ``config.step`` snapshots.

        Parameters
        ----------
        first, last : int, optional
            First and last end index, inclusive (default: the whole record).

        Returns
        -------
        numpy.ndarray
        """
        lo = self.first_end if first is None else int(first)
        hi = self.x.shape[1] - 1 if last is None else int(last)
        if lo < self.first_end or hi > self.x.shape[1] - 1 or hi < lo:
            raise ConfigError(
                f"window ends must lie in [{self.first_end}, "
                f"{self.x.shape[1] - 1}], got {lo}..{hi}."
            )
        return np.arange(lo, hi + 1, self.cfg.step)

    def _windows(self, e: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Window stacks (K, n, L-1) of X and X' and (K, m, L-1) of U (copies)."""
        big_l = self.cfg.length
        starts = e - (big_l - 1)
        xk = sliding_window_view(self.x[:, :-1], big_l - 1, axis=1)[:, starts]
        xp = sliding_window_view(self.x[:, 1:], big_l - 1, axis=1)[:, starts]
        uw = sliding_window_view(self.u, big_l - 1, axis=1)[:, starts]
        return (
            np.ascontiguousarray(xk.transpose(1, 0, 2)),
            np.ascontiguousarray(xp.transpose(1, 0, 2)),
            np.ascontiguousarray(uw.transpose(1, 0, 2)),
        )

    def condition(self, ends: np.ndarray | int) -> np.ndarray:
        """Exact cond(Omega) (with constant inputs dropped) of the windows ending at ``ends``."""
        e = np.atleast_1d(np.asarray(ends, dtype=int))
        xk, _, uw = self._windows(e)
        out = np.empty(e.size)
        for i in range(e.size):
            keep = ~(
                np.ptp(uw[i], axis=1)
                <= self.cfg.const_tol * np.maximum(1.0, np.abs(uw[i]).max(axis=1))
            )
            s = np.linalg.svd(np.vstack([xk[i], uw[i][keep]]), compute_uv=False)
            out[i] = s[0] / s[-1] if s[-1] > 0 else np.inf
        return out

    def identify(self, ends: np.ndarray | int) -> WindowedModels:
        """Identify the windows ending at ``ends`` (batched; see module docstring).

        Parameters
        ----------
        ends : int or numpy.ndarray
            Index (or indices) of each window's last snapshot, >= L - 1.

        Returns
        -------
        WindowedModels
        """
        e = np.atleast_1d(np.asarray(ends, dtype=int))
        big_l = self.cfg.length
        if e.size and (e.min() < big_l - 1 or e.max() > self.x.shape[1] - 1):
            raise ConfigError(f"window ends must lie in [{big_l - 1}, {self.x.shape[1] - 1}].")
        n, m, r = self.x.shape[0], self.u.shape[0], self.cfg.rank
        starts = e - (big_l - 1)
        u_views = sliding_window_view(self.u, big_l - 1, axis=1)  # (m, N-L+1, L-1)
        uw = u_views[:, starts]  # (m, K, L-1), small
        spread = uw.max(axis=2) - uw.min(axis=2)
        scale = np.maximum(1.0, np.abs(uw).max(axis=2))
        dropped = (spread <= self.cfg.const_tol * scale).T  # (K, m)
        k = e.size
        out = {
            "A": np.zeros((k, n, n)),
            "B": np.zeros((k, n, m)),
            "A_tilde": np.zeros((k, r, r)),
            "B_tilde": np.zeros((k, r, m)),
            "U_hat": np.zeros((k, n, r)),
            "cond": np.zeros(k),
            "gap": np.zeros(k),
        }
        for pattern in np.unique(dropped, axis=0):
            sel = np.nonzero(np.all(dropped == pattern, axis=1))[0]
            keep = ~pattern
            q = n + int(keep.sum())
            if big_l - 1 < q:
                raise DataError(
                    f"a window of {big_l} snapshots has {big_l - 1} pairs, fewer than "
                    f"the {q} regressors; use a longer window."
                )
            # the record stacked as [X; U_kept; X'] (q + n, N-1): windows are views of it
            z = np.ascontiguousarray(np.vstack([self.x[:, :-1], self.u[keep], self.x[:, 1:]]))
            st = starts[sel]
            steps = np.diff(st)
            if st.size > 1 and np.all(steps == steps[0]) and steps[0] > 0:
                idx = slice(int(st[0]), int(st[-1]) + 1, int(steps[0]))  # strided view, no copy
            else:
                idx = st
            omx = sliding_window_view(z, big_l - 1, axis=1)[:, idx].transpose(1, 0, 2)
            res = _threaded(_solve_batch, [omx], self.cfg, self.workers, n)
            for key in ("A", "A_tilde", "U_hat", "cond", "gap"):
                out[key][sel] = res[key]
            out["B"][np.ix_(sel, np.arange(n), np.nonzero(keep)[0])] = res["B"]
            out["B_tilde"][np.ix_(sel, np.arange(r), np.nonzero(keep)[0])] = res["B_tilde"]
        return WindowedModels(
            ends=e,
            A=out["A"],
            B=out["B"],
            A_tilde=out["A_tilde"],
            B_tilde=out["B_tilde"],
            U_hat=out["U_hat"],
            dropped=dropped,
            cond_omega=out["cond"],
            sigma_gap=out["gap"],
            config=self.cfg,
            dt=self.dt,
        )


def identify_stack(
    x_windows: np.ndarray, u_windows: np.ndarray, config: WindowConfig
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Identify models from a stack of arbitrary windows (e.g. filter posterior histories).

    Parameters
    ----------
    x_windows : numpy.ndarray
        (K, n, L) state windows (L snapshots each).
    u_windows : numpy.ndarray
        (K, m, L - 1) input windows.
    config : WindowConfig
        Rank, method, ridge, p, const_tol (length is taken from the arrays).

    Returns
    -------
    dict of numpy.ndarray
        ``A`` (K, n, n), ``B`` (K, n, m), ``A_tilde`` (K, r, r), ``B_tilde`` (K, r, m),
        ``U_hat`` (K, n, r) and ``dropped`` (K, m).
    """
    xw = np.asarray(x_windows, float)
    uw = np.asarray(u_windows, float)
    k, n, big_l = xw.shape
    m = uw.shape[1]
    spread = uw.max(axis=2) - uw.min(axis=2)
    dropped = spread <= config.const_tol * np.maximum(1.0, np.abs(uw).max(axis=2))
    r = config.rank
    out = {
        "A": np.zeros((k, n, n)),
        "B": np.zeros((k, n, m)),
        "A_tilde": np.zeros((k, r, r)),
        "B_tilde": np.zeros((k, r, m)),
        "U_hat": np.zeros((k, n, r)),
        "dropped": dropped,
    }
    for pattern in np.unique(dropped, axis=0):
        sel = np.nonzero(np.all(dropped == pattern, axis=1))[0]
        keep = np.nonzero(~pattern)[0]
        omx = np.concatenate([xw[sel, :, :-1], uw[sel][:, keep], xw[sel, :, 1:]], axis=1)
        res = _solve_batch(omx, config, n)
        for key in ("A", "A_tilde", "U_hat"):
            out[key][sel] = res[key]
        out["B"][np.ix_(sel, np.arange(n), keep)] = res["B"]
        out["B_tilde"][np.ix_(sel, np.arange(r), keep)] = res["B_tilde"]
    return out
