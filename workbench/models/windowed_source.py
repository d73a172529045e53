"""W-DMD model sources: the model of the window ending at k - 1, for every filter run.

Two implementations of :class:`~workbench.models.source.ModelSource` over the same public
identification (:mod:`workbench.models.windowed`: :meth:`WindowedDMDc.identify` over a record,
:func:`identify_stack` over separate windows), which takes every variant of ``conf/model``: the
batched ``ls`` / ``proctor`` fast path, and the noise-robust ``bcls`` / ``iv`` / ``tls`` with
their kinematic and stabilised forms window by window:

* :class:`WindowedSource` — over whole records known in advance (the measurement and truth
  protocols): windows are identified in chunks as the filter advances, so memory holds one
  chunk of models per record, not one model per step;
* :class:`OnlineWindowedSource` — from a trailing buffer of L snapshots fed step by step: the
  filter's own posteriors (the estimate protocol) or measurements as they arrive (a digital
  twin; :class:`workbench.live.Estimator`). Memory O(L n) per run.

Both work in full coordinates (A = U^ A~ U^T, 16 x 16) or in the reduced coordinates
z = U^T x (A~, B~, H_k = H U^_k and the basis change T_k = U^_k^T U^_(k-1) at a refresh,
method.md §4). :func:`fit_window` identifies one window (the first model of a run, a fixed
model) and returns its :class:`~workbench.models.dmdc.DMDcModel`.
"""

from __future__ import annotations

import numpy as np

from workbench.errors import ConfigError
from workbench.models.dmdc import DMDcModel
from workbench.models.source import ModelStep, RefreshPolicy
from workbench.models.windowed import (
    WindowConfig,
    WindowedDMDc,
    WindowedModels,
    identify_stack,
)

KEYS_FULL = ("A", "B")
KEYS_REDUCED = ("A_tilde", "B_tilde", "U_hat")


def fit_window(
    x: np.ndarray,
    u: np.ndarray,
    config: WindowConfig,
    dt: float,
    *,
    r_diag: np.ndarray | None = None,
    scale: np.ndarray | None = None,
) -> DMDcModel:
    """Identify one window with any method of ``conf/model`` (:func:`identify_stack`).

    Parameters
    ----------
    x : numpy.ndarray
        (n, L) snapshots.
    u : numpy.ndarray
        (m, L - 1) inputs.
    config : WindowConfig
        Identification settings.
    dt : float
        Step, s.
    r_diag, scale : numpy.ndarray, optional
        (n,) sensor noise variances and channel scales (robust methods).

    Returns
    -------
    DMDcModel
        The window's model (reduced coordinates on the fast path only; ``moved_eigs``: the
        eigenvalues the stabilisation moved).
    """
    res = identify_stack(x[None], u[None], config, dt, r_diag=r_diag, scale=scale)
    return res.model(0)


class _RunModels:
    """The model each run has in force, and the step it produces (full or reduced)."""

    def __init__(self, bsz: int, n: int, m: int, r: int, reduced: bool, h: np.ndarray | None):
        self.reduced, self.h = reduced, h
        keys = KEYS_REDUCED if reduced else KEYS_FULL
        shapes = {"A": (n, n), "B": (n, m), "A_tilde": (r, r), "B_tilde": (r, m), "U_hat": (n, r)}
        self.cur = {k: np.zeros((bsz,) + shapes[k]) for k in keys}
        self.prev_u: np.ndarray | None = None
        if reduced and h is None:
            raise ConfigError("reduced coordinates need the observation matrix H.")

    def set(self, i: int | np.ndarray, models: DMDcModel | WindowedModels) -> None:
        """Runs ``i`` take a model (or, for an index array, one window of a stack each)."""
        for k, v in self.cur.items():
            v[i] = getattr(models, k)

    def step(self, k: int, start: int, refreshed: np.ndarray) -> ModelStep:
        if not self.reduced:
            return ModelStep(self.cur["A"], self.cur["B"], refreshed)
        uh = self.cur["U_hat"]
        t_k = None
        if k > start and refreshed.any():  # z_new = U^_k^T U^_(k-1) z_old
            t_k = uh.transpose(0, 2, 1) @ self.prev_u
        self.prev_u = uh.copy()
        h_k = self.h @ uh
        return ModelStep(self.cur["A_tilde"], self.cur["B_tilde"], refreshed, h_k, t_k, uh)


class WindowedSource:
    """W-DMD models over records known in advance (batched over windows, chunked in time).

    Parameters
    ----------
    data : numpy.ndarray
        (S, T, n) identification data per record (scaled; gaps filled).
    inputs : numpy.ndarray
        (S, T, m) inputs.
    config : WindowConfig
        Identification settings.
    policy : RefreshPolicy
        The refresh rule (which windows are needed).
    rows : numpy.ndarray of int
        (B,) the record of each run.
    start : int
        First step with a prior.
    dt : float
        Step, s.
    coordinates : {"full", "reduced"}
        Filter coordinates.
    h : numpy.ndarray, optional
        (q, n) observation matrix (reduced coordinates: H_k = H U^_k).
    r_diag, scale : numpy.ndarray, optional
        (S, n) sensor noise variances and channel scales (robust methods).
    chunk : int
        Windows identified at once per record.
    """

    def __init__(
        self,
        data: np.ndarray,
        inputs: np.ndarray,
        config: WindowConfig,
        policy: RefreshPolicy,
        *,
        rows: np.ndarray,
        start: int,
        dt: float,
        coordinates: str = "full",
        h: np.ndarray | None = None,
        r_diag: np.ndarray | None = None,
        scale: np.ndarray | None = None,
        chunk: int = 256,
    ) -> None:
        self.data, self.inputs, self.cfg, self.policy = data, inputs, config, policy
        self.rows, self.start, self.dt, self.chunk = np.asarray(rows, int), start, dt, chunk
        self.r_diag, self.scale = r_diag, scale
        reduced = _check_coordinates(coordinates, config)
        s, t_len, n = data.shape
        self.t_len = t_len
        self.runs = _RunModels(self.rows.size, n, inputs.shape[2], config.rank, reduced, h)
        self.moved = np.zeros(s, int)  # eigenvalues moved by the stabilisation, per record
        self._groups = [(int(r), np.nonzero(self.rows == r)[0]) for r in np.unique(self.rows)]
        self._wdmd: list[WindowedDMDc | None] = [None] * s
        self._blocks: list[dict] = [{} for _ in range(s)]

    def window(self, s: int, end: int) -> DMDcModel:
        """The model of record ``s``'s window ending at ``end`` (identified on demand).

        Parameters
        ----------
        s : int
            Record.
        end : int
            Index of the window's last snapshot.

        Returns
        -------
        DMDcModel
            Its model (reduced coordinates on the fast path only).
        """
        blk = self._blocks[s]
        if end not in blk.get("index", {}):
            blk.clear()
            blk.update(self._identify_block(s, end))
        return blk["models"].model(blk["index"][end])

    def _identify_block(self, s: int, end: int) -> dict:
        """The next ``chunk`` windows the policy can use, from ``end`` on (robust: ``end``).

        A robust window is identified only when asked for (each costs a long-window fit, and
        the threshold policy asks for few); ends only grow, so each window is fitted once.
        """
        if self._wdmd[s] is None:
            rd = None if self.r_diag is None else self.r_diag[s]
            sc = None if self.scale is None else self.scale[s]
            self._wdmd[s] = WindowedDMDc(
                self.data[s].T, self.inputs[s].T, self.cfg, self.dt, r_diag=rd, scale=sc
            )
        if self.cfg.fast:
            ends = self.policy.ends(self.start, self.t_len)
            if ends is None or end not in set(ends.tolist()):
                ends = np.arange(end, self.t_len - 1)
            ends = ends[ends >= end][: self.chunk]
        else:
            ends = np.array([end])
        res = self._wdmd[s].identify(ends)
        self.moved[s] += int(res.moved_eigs.sum())
        return {"models": res, "index": {int(e): i for i, e in enumerate(ends)}}

    def model(self, k: int, refresh: np.ndarray, posterior: np.ndarray) -> ModelStep:  # noqa: ARG002
        """The model in force at step ``k`` (the window ending at k - 1 for refreshed runs).

        Parameters
        ----------
        k : int
            Step of the prior.
        refresh : numpy.ndarray
            (B,) bool, runs whose refresh policy asks for a new model.
        posterior : numpy.ndarray
            (B, n) posteriors x^_{k-1}.

        Returns
        -------
        ModelStep
        """
        refresh = refresh | (k == self.start)
        if refresh.all():  # one lookup per record, all its runs at once
            groups = self._groups
        else:
            runs = np.nonzero(refresh)[0]
            groups = [(int(r), runs[self.rows[runs] == r]) for r in np.unique(self.rows[runs])]
        for rec, idx in groups:
            self.runs.set(idx, self.window(rec, k - 1))
        return self.runs.step(k, self.start, refresh)


class OnlineWindowedSource:
    """W-DMD models from a trailing buffer of the last L snapshots, fed step by step.

    Parameters
    ----------
    config : WindowConfig
        Identification settings (``length`` = L).
    x_window : numpy.ndarray
        (B, L, n) the first window's snapshots (ending at ``start - 1``).
    u_window : numpy.ndarray
        (B, L - 1, m) its inputs.
    start : int
        First step with a prior.
    dt : float
        Step, s.
    coordinates : {"full", "reduced"}
        Filter coordinates.
    h : numpy.ndarray, optional
        (q, n) observation matrix (reduced coordinates).
    inputs : numpy.ndarray, optional
        (B, T, m) inputs of whole records: then each :meth:`model` call appends the previous
        posterior (lifted to the full state) as the newest snapshot (the estimate protocol);
        without it the caller appends snapshots with :meth:`push` (measurements, live).
    r_diag, scale : numpy.ndarray, optional
        (B, n) sensor noise variances and channel scales (robust methods).
    """

    def __init__(
        self,
        config: WindowConfig,
        x_window: np.ndarray,
        u_window: np.ndarray,
        *,
        start: int,
        dt: float,
        coordinates: str = "full",
        h: np.ndarray | None = None,
        inputs: np.ndarray | None = None,
        r_diag: np.ndarray | None = None,
        scale: np.ndarray | None = None,
    ) -> None:
        self.cfg, self.start, self.dt, self.inputs = config, start, dt, inputs
        self.r_diag, self.scale = r_diag, scale
        bsz, big_l, n = x_window.shape
        if big_l != config.window or u_window.shape[:2] != (bsz, big_l - 1):
            raise ConfigError(
                f"the first window must hold {config.window} snapshots and "
                f"{config.window - 1} inputs per run, got {x_window.shape} and {u_window.shape}."
            )
        reduced = _check_coordinates(coordinates, config)
        self.runs = _RunModels(bsz, n, u_window.shape[2], config.rank, reduced, h)
        self.moved = np.zeros(bsz, int)
        # doubled ring buffers: the window is always the contiguous slice [pos, pos + L)
        self._x = np.concatenate([x_window, x_window], axis=1)
        self._u = np.concatenate([u_window, u_window], axis=1)
        self._px = self._pu = 0
        self._models: dict | None = None

    def push(self, x: np.ndarray, u_prev: np.ndarray) -> None:
        """Append the newest snapshot to the window (the oldest drops out).

        Parameters
        ----------
        x : numpy.ndarray
            (B, n) snapshot x_j.
        u_prev : numpy.ndarray
            (B, m) input u_(j-1) that led to it.
        """
        big_l = self.cfg.window
        self._x[:, self._px] = self._x[:, self._px + big_l] = x
        self._u[:, self._pu] = self._u[:, self._pu + big_l - 1] = u_prev
        self._px = (self._px + 1) % big_l
        self._pu = (self._pu + 1) % (big_l - 1)

    def windows(self) -> tuple[np.ndarray, np.ndarray]:
        """The current windows: (B, L, n) snapshots, oldest first, and (B, L - 1, m) inputs."""
        big_l = self.cfg.window
        return (
            self._x[:, self._px : self._px + big_l],
            self._u[:, self._pu : self._pu + big_l - 1],
        )

    def _identify(self, runs: np.ndarray) -> None:
        xw, uw = self.windows()
        res = identify_stack(
            xw[runs].transpose(0, 2, 1),
            uw[runs].transpose(0, 2, 1),
            self.cfg,
            self.dt,
            r_diag=None if self.r_diag is None else self.r_diag[runs],
            scale=None if self.scale is None else self.scale[runs],
        )
        self.moved[runs] += res.moved_eigs
        self.runs.set(runs, res)

    def model(self, k: int, refresh: np.ndarray, posterior: np.ndarray) -> ModelStep:
        """The model in force at step ``k``, identified on the buffer ending at k - 1.

        Parameters
        ----------
        k : int
            Step of the prior.
        refresh : numpy.ndarray
            (B,) bool, runs whose refresh policy asks for a new model.
        posterior : numpy.ndarray
            (B, n) posteriors x^_{k-1} (appended to the window when ``inputs`` is set).

        Returns
        -------
        ModelStep
        """
        if self.inputs is not None and k > self.start:
            x_prev = posterior
            if self.runs.reduced:  # the posterior is in the basis of step k - 1
                x_prev = (self.runs.cur["U_hat"] @ posterior[:, :, None])[..., 0]
            self.push(x_prev, self.inputs[:, k - 2])
        refresh = refresh | (k == self.start)
        runs = np.nonzero(refresh)[0]
        if runs.size:
            self._identify(runs)
        return self.runs.step(k, self.start, refresh)


def _check_coordinates(coordinates: str, config: WindowConfig) -> bool:
    if coordinates not in ("full", "reduced"):
        raise ConfigError(f"coordinates must be 'full' or 'reduced', got {coordinates!r}.")
    if coordinates == "reduced" and not config.fast:
        raise ConfigError(
            "reduced coordinates need the ls or proctor W-DMD (a basis U^); "
            f"{config.method!r} gives full-state models."
        )
    return coordinates == "reduced"
