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

**Every method.** :meth:`WindowedDMDc.identify` and :func:`identify_stack` take every
identification method of :class:`WindowConfig`: the batched path above where ``config.fast``
(``ls``/``proctor`` without kinematic structure or stabilisation), and otherwise the
noise-robust estimators (``bcls``, ``iv``, ``tls``, kinematic, stabilised) window by window with
:func:`workbench.models.robust.fit_robust` (serially; they are meant for long windows refreshed
every few seconds). Both return :class:`WindowedModels`, whose :meth:`WindowedModels.model` is
the :class:`~workbench.models.dmdc.DMDcModel` of one window (for a robust window: equal to
``fit_robust`` on it). Robust windows have no reduced coordinates (``A_tilde``, ``B_tilde``,
``U_hat`` are None) and no sigma_r / sigma_(r+1) (NaN); they record the eigenvalues the
stabilisation moved (``moved_eigs``, zero on the fast path).

When a filter takes a new model (``every``, ``every_n``, ``threshold``, ``never``) is decided by
:class:`workbench.models.source.RefreshPolicy`; :mod:`workbench.models.windowed_source` serves
the windows' models to the filters. The settings are :class:`WindowConfig`
(:mod:`workbench.models.window_config`), the batched solvers
:mod:`workbench.models.window_solvers`; this module groups the windows, runs the chunks and
holds BLAS.
"""

from __future__ import annotations

import contextlib
import functools
import os
import threading
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import threadpoolctl
from numpy.lib.stride_tricks import sliding_window_view

from workbench.errors import ConfigError, DataError
from workbench.models._checks import as_snapshots, check_dt, check_inputs, check_rank
from workbench.models.dmdc import constant_inputs
from workbench.models.window_config import REFRESH, WindowConfig
from workbench.models.window_models import WindowedModels, robust_extras, robust_windows
from workbench.models.window_solvers import identify_windows

__all__ = [
    "BLAS_THREADS",
    "REFRESH",
    "WindowConfig",
    "WindowedDMDc",
    "WindowedModels",
    "identify_stack",
]


def _solve_batch(omx: np.ndarray, cfg: WindowConfig, n: int) -> dict:
    """Identify K windows at once from the stacked window matrices [X; U_kept; X'] (K, q+n, L-1).

    BLAS is held at :data:`BLAS_THREADS` threads meanwhile.
    """
    with _blas_limited():
        return identify_windows(omx, cfg, n)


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
    """Windowed identification over one record, for every method of :class:`WindowConfig`.

    Parameters
    ----------
    snapshots : numpy.ndarray
        (n, N) record, states as rows (any scaling; method.md z-scores first).
    inputs : numpy.ndarray
        (m, N-1) or (m, N) inputs.
    config : WindowConfig
        Window settings (the batched path where ``config.fast``, else window by window with
        :func:`~workbench.models.robust.fit_robust`; module docstring).
    dt : float
        Sampling interval, s.
    workers : int, optional
        Threads for the batched solve (default: the usable cores, at most 4); BLAS is
        held at :data:`BLAS_THREADS` threads while they run.
    r_diag : numpy.ndarray, optional
        (n,) sensor noise variances of the record (scaled units; used by ``bcls`` only).
    scale : numpy.ndarray, optional
        (n,) channel scales, physical standard deviations (used by ``kinematic`` only).
    """

    def __init__(
        self,
        snapshots: np.ndarray,
        inputs: np.ndarray,
        config: WindowConfig,
        dt: float,
        workers: int | None = None,
        *,
        r_diag: np.ndarray | None = None,
        scale: np.ndarray | None = None,
    ) -> None:
        # row-major copies: the window views and the per-window input ranges then run along
        # contiguous memory (a transposed record made the constant-input test ~10 us/window)
        self.x = np.ascontiguousarray(as_snapshots(snapshots))
        self.u = np.ascontiguousarray(check_inputs(self.x, inputs))
        self.cfg = config
        self.dt = check_dt(dt)
        self.workers = _default_workers(workers)
        n, big_n = self.x.shape
        self.r_diag, self.scale = robust_extras(config, 1, n, r_diag, scale)
        check_rank(config.rank, n)
        if config.window > big_n:
            raise ConfigError(
                f"the window length {config.window} is longer than the record ({big_n} snapshots)."
            )
        q = n + self.u.shape[0]
        if config.window - 1 < q and config.method == "proctor" and config.p is None:
            raise ConfigError(
                f"a window of {config.window} snapshots has fewer pairs than the "
                f"{q} regressors; use a longer window or a smaller p."
            )

    @property
    def first_end(self) -> int:
        """Index of the last snapshot of the earliest possible window."""
        return self.cfg.window - 1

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
        big_l = self.cfg.window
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
            keep = ~constant_inputs(uw[i], self.cfg.const_tol)
            s = np.linalg.svd(np.vstack([xk[i], uw[i][keep]]), compute_uv=False)
            out[i] = s[0] / s[-1] if s[-1] > 0 else np.inf
        return out

    def identify(self, ends: np.ndarray | int) -> WindowedModels:
        """Identify the windows ending at ``ends`` (batched or window by window; module docstring).

        Parameters
        ----------
        ends : int or numpy.ndarray
            Index (or indices) of each window's last snapshot, >= L - 1.

        Returns
        -------
        WindowedModels
        """
        e = np.atleast_1d(np.asarray(ends, dtype=int))
        big_l = self.cfg.window
        if e.size and (e.min() < big_l - 1 or e.max() > self.x.shape[1] - 1):
            raise ConfigError(f"window ends must lie in [{big_l - 1}, {self.x.shape[1] - 1}].")
        if not self.cfg.fast:
            return self._identify_robust(e)
        n, m, r = self.x.shape[0], self.u.shape[0], self.cfg.rank
        starts = e - (big_l - 1)
        u_views = sliding_window_view(self.u, big_l - 1, axis=1)  # (m, N-L+1, L-1)
        uw = u_views[:, starts]  # (m, K, L-1), small
        dropped = constant_inputs(uw.transpose(1, 0, 2), self.cfg.const_tol)  # (K, m)
        out = _Parts.empty(e.size, n, m, r)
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
            out.put(sel, np.nonzero(keep)[0], res)
        return out.models(e, dropped, self.cfg, self.dt)

    def _identify_robust(self, e: np.ndarray) -> WindowedModels:
        """The windows ending at ``e``, one :func:`fit_robust` each (noise-robust methods)."""
        big_l = self.cfg.window
        xv = sliding_window_view(self.x, big_l, axis=1).transpose(1, 0, 2)  # (J, n, L) view
        uv = sliding_window_view(self.u, big_l - 1, axis=1).transpose(1, 0, 2)
        rd = None if self.r_diag is None else self.r_diag[0]
        sc = None if self.scale is None else self.scale[0]
        return robust_windows(xv, uv, self.cfg, self.dt, e - (big_l - 1), e, r_diag=rd, scale=sc)


def identify_stack(
    x_windows: np.ndarray,
    u_windows: np.ndarray,
    config: WindowConfig,
    dt: float,
    *,
    r_diag: np.ndarray | None = None,
    scale: np.ndarray | None = None,
) -> WindowedModels:
    """Identify models from a stack of arbitrary windows (e.g. filter posterior histories).

    Every method of :class:`WindowConfig`: the batched solve where ``config.fast``, else one
    :func:`~workbench.models.robust.fit_robust` per window (module docstring).

    Parameters
    ----------
    x_windows : numpy.ndarray
        (K, n, L) state windows (L snapshots each).
    u_windows : numpy.ndarray
        (K, m, L - 1) input windows.
    config : WindowConfig
        Rank, method and its settings (length is taken from the arrays).
    dt : float
        Sampling interval, s.
    r_diag, scale : numpy.ndarray, optional
        Sensor noise variances (``bcls``) and channel scales (``kinematic``): (n,) for every
        window or (K, n), one row per window.

    Returns
    -------
    WindowedModels
        ``ends`` holds L - 1 (each window's last snapshot within itself).
    """
    xw = np.asarray(x_windows, float)
    uw = np.asarray(u_windows, float)
    k, n, big_l = xw.shape
    ends = np.full(k, big_l - 1)
    dt = check_dt(dt)
    if not config.fast:
        return robust_windows(xw, uw, config, dt, np.arange(k), ends, r_diag=r_diag, scale=scale)
    dropped = constant_inputs(uw, config.const_tol)  # (K, m)
    out = _Parts.empty(k, n, uw.shape[1], config.rank)
    for pattern in np.unique(dropped, axis=0):
        sel = np.nonzero(np.all(dropped == pattern, axis=1))[0]
        keep = np.nonzero(~pattern)[0]
        omx = np.concatenate([xw[sel, :, :-1], uw[sel][:, keep], xw[sel, :, 1:]], axis=1)
        out.put(sel, keep, _solve_batch(omx, config, n))
    return out.models(ends, dropped, config, dt)


class _Parts:
    """The fast path's per-window arrays, filled group by group (constant-input patterns)."""

    def __init__(self, arrays: dict[str, np.ndarray]):
        self.arrays = arrays

    @classmethod
    def empty(cls, k: int, n: int, m: int, r: int) -> _Parts:
        """Zeros for ``k`` windows of ``n`` states, ``m`` inputs and rank ``r``."""
        shapes = {
            "A": (k, n, n),
            "B": (k, n, m),
            "A_tilde": (k, r, r),
            "B_tilde": (k, r, m),
            "U_hat": (k, n, r),
            "cond": (k,),
            "gap": (k,),
        }
        return cls({key: np.zeros(shape) for key, shape in shapes.items()})

    def put(self, sel: np.ndarray, keep: np.ndarray, res: dict[str, np.ndarray]) -> None:
        """Store the solves of windows ``sel`` fitted with the inputs ``keep`` (indices)."""
        a = self.arrays
        for key in ("A", "A_tilde", "U_hat", "cond", "gap"):
            a[key][sel] = res[key]
        a["B"][np.ix_(sel, np.arange(a["B"].shape[1]), keep)] = res["B"]
        a["B_tilde"][np.ix_(sel, np.arange(a["B_tilde"].shape[1]), keep)] = res["B_tilde"]

    def models(self, ends, dropped, config: WindowConfig, dt: float) -> WindowedModels:
        """The filled arrays as :class:`WindowedModels` (nothing moved by stabilisation)."""
        a = self.arrays
        return WindowedModels(
            ends=np.asarray(ends, int),
            A=a["A"],
            B=a["B"],
            A_tilde=a["A_tilde"],
            B_tilde=a["B_tilde"],
            U_hat=a["U_hat"],
            dropped=dropped,
            cond_omega=a["cond"],
            sigma_gap=a["gap"],
            moved_eigs=np.zeros(len(a["cond"]), int),
            config=config,
            dt=dt,
        )
