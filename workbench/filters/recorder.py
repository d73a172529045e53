"""What :func:`~workbench.filters.engine.run_filters` keeps of a batch of filter runs.

:class:`FilterResult` is the container it returns; :class:`Recorder` (a :class:`StepArrays`)
allocates its per-step arrays and fills them after every
:meth:`~workbench.filters.engine.FilterBank.step`;
:func:`nees` is the consistency diagnostic against a known truth.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING

import numpy as np

if TYPE_CHECKING:
    from workbench.filters.engine import FilterBank, StepOutput
    from workbench.models.source import ModelStep, RefreshTracker


@dataclass
class FilterResult:
    """Outputs of :func:`~workbench.filters.engine.run_filters` (axes: run, step ``first + j``).

    Attributes
    ----------
    first : int
        Absolute step of index 0 of the per-step arrays (``start - 1`` by default).
    x_post, x_prior : numpy.ndarray
        (B, T', n) posteriors x^_k and priors x^-_k (NaN before ``start``), in the full state
        when the source works in reduced coordinates (x = U^_k z).
    lam, nis, n_obs : numpy.ndarray
        (B, T') fading factor, normalised innovation squared g^T S^-1 g, observed rows.
    p_diag : numpy.ndarray
        (B, T', n) posterior variances diag(P_k) in the full state (diag(U P_z U^T) in
        reduced coordinates): the filter's own uncertainty.
    nees : numpy.ndarray
        (B, T') normalised estimation error squared e^T P^-1 e over the first ``truth`` states
        when a truth was given (a diagnostic: the filter never sees it), NaN otherwise and in
        reduced coordinates (P there is singular in the full state).
    refreshed : numpy.ndarray
        (B, T') bool, a new model took over at this step.
    q_scale, r_scale : numpy.ndarray
        (B, T') noise scales s_q, s_r in force after the step (1 except for the adaptive
        filter, :mod:`workbench.filters.scales`).
    forecast_error, threshold : numpy.ndarray
        (B, T') trailing forecast error and (B,) threshold of the threshold policy (NaN if
        unused).
    counters : dict of numpy.ndarray
        Safeguard counts per run: ``psd_q``, ``psd_r`` (projections), ``lambda_capped``.
    cov_runs : numpy.ndarray
        Runs whose per-step covariances and transitions are kept (RTS smoothing):
        ``P_post``, ``P_prior`` (C, T', n, n), ``A_used`` (C, T', n, n) and, in reduced
        coordinates, ``z_post``, ``z_prior`` (C, T', r) and ``U_used`` (C, T', N, r).
    model_runs, model_steps : numpy.ndarray
        Runs and absolute steps at which the full-state models in force are kept:
        ``A_models`` (M, K, N, N), ``B_models`` (M, K, N, m) (forecasts).
    Q_final, R_final, P_final : numpy.ndarray
        Final covariances.
    """

    first: int
    x_post: np.ndarray
    x_prior: np.ndarray
    lam: np.ndarray
    nis: np.ndarray
    n_obs: np.ndarray
    p_diag: np.ndarray
    nees: np.ndarray
    refreshed: np.ndarray
    forecast_error: np.ndarray
    threshold: np.ndarray
    counters: dict
    q_scale: np.ndarray | None = None
    r_scale: np.ndarray | None = None
    cov_runs: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    P_post: np.ndarray | None = None
    P_prior: np.ndarray | None = None
    A_used: np.ndarray | None = None
    z_post: np.ndarray | None = None
    z_prior: np.ndarray | None = None
    U_used: np.ndarray | None = None
    model_runs: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    model_steps: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    A_models: np.ndarray | None = None
    B_models: np.ndarray | None = None
    Q_final: np.ndarray | None = None
    R_final: np.ndarray | None = None
    P_final: np.ndarray | None = None


class StepArrays:
    """The per-step arrays of a :class:`FilterResult` for B runs over T' steps.

    Allocated as a result before its first step holds them (NaN, lambda = 1, no observations,
    no refresh, noise scales 1); the batch :class:`Recorder` and the live replay's recorder
    (:mod:`workbench.live.recorder`) fill them.

    Parameters
    ----------
    bsz, tl, n_full, first : int
        Runs, steps kept, dimension of the full state, absolute step of index 0.
    """

    def __init__(self, bsz: int, tl: int, n_full: int, first: int) -> None:
        self.first = first
        self.x_post = np.full((bsz, tl, n_full), np.nan)
        self.x_prior = np.full((bsz, tl, n_full), np.nan)
        self.lam = np.ones((bsz, tl))
        self.nis = np.full((bsz, tl), np.nan)
        self.n_obs = np.zeros((bsz, tl), int)
        self.p_diag = np.full((bsz, tl, n_full), np.nan)
        self.nees = np.full((bsz, tl), np.nan)
        self.refreshed = np.zeros((bsz, tl), bool)
        self.q_scale, self.r_scale = np.ones((bsz, tl)), np.ones((bsz, tl))
        self.ferr = np.full((bsz, tl), np.nan)

    def per_step(self) -> dict:
        """The per-step fields of :class:`FilterResult` (and ``first``) by their names."""
        return {
            "first": self.first,
            "x_post": self.x_post,
            "x_prior": self.x_prior,
            "lam": self.lam,
            "nis": self.nis,
            "n_obs": self.n_obs,
            "p_diag": self.p_diag,
            "nees": self.nees,
            "refreshed": self.refreshed,
            "forecast_error": self.ferr,
            "q_scale": self.q_scale,
            "r_scale": self.r_scale,
        }


class Recorder(StepArrays):
    """Allocates and fills the per-step outputs of :func:`~workbench.filters.engine.run_filters`.

    Parameters
    ----------
    bsz, t_len, first, n_full : int
        Runs, steps of the records, first step kept, dimension of the full state.
    cov_runs, model_runs : numpy.ndarray of int
        Runs whose covariances (RTS smoothing), resp. full-state models, are kept.
    model_steps : numpy.ndarray of int
        Absolute steps at which the ``model_runs`` keep their model.
    truth : numpy.ndarray, optional
        (S, T, n_t) true states per record (the NEES diagnostic).
    rows : numpy.ndarray of int, optional
        (B,) the record each run filters.
    """

    def __init__(
        self, bsz, t_len, first, n_full, cov_runs, model_runs, model_steps, truth=None, rows=None
    ) -> None:
        super().__init__(bsz, t_len - first, n_full, first)
        self.truth, self.rows = truth, rows  # (S, T, n_t) per record (or None), run -> record
        self.cov_runs, self.model_runs = cov_runs, model_runs
        self.model_steps = np.asarray(model_steps, int)
        self.cov: dict[str, np.ndarray] = {}
        self.models: dict[str, np.ndarray] = {}

    def posterior(self, k: int, x: np.ndarray, p: np.ndarray, u: np.ndarray | None) -> None:
        """The posterior at step k and its variances (lifted when a basis U is given).

        Parameters
        ----------
        k : int
            Absolute step.
        x, p : numpy.ndarray
            (B, n) posteriors and (B, n, n) their covariances.
        u : numpy.ndarray or None
            (B, N, n) basis of reduced coordinates (x = U z), None in the full state.
        """
        if k < self.first:
            return
        j = k - self.first
        if u is None:
            self.x_post[:, j] = x
            self.p_diag[:, j] = np.einsum("bii->bi", p)
        else:
            self.x_post[:, j] = _lift(u, x)
            self.p_diag[:, j] = np.einsum("bnr,brs,bns->bn", u, p, u)
        if self.truth is not None and u is None:
            self.nees[:, j] = nees(self.truth[self.rows, k], x, p)

    def step(self, k: int, out: StepOutput, bank: FilterBank, model: ModelStep) -> None:
        """Keep what step k produced.

        Parameters
        ----------
        k : int
            Absolute step.
        out : StepOutput
            What :meth:`FilterBank.step` returned.
        bank : FilterBank
            The bank after the step (posterior, noise scales).
        model : ModelStep
            The model in force at the step.
        """
        j = k - self.first
        if j < 0:
            return
        self.posterior(k, bank.x, bank.P, model.U)
        self.x_prior[:, j] = out.x_prior if model.U is None else _lift(model.U, out.x_prior)
        self.lam[:, j], self.nis[:, j], self.n_obs[:, j] = out.lam, out.nis, out.n_obs
        self.refreshed[:, j] = model.refreshed
        self.q_scale[:, j], self.r_scale[:, j] = bank.q_scale, bank.r_scale
        c = self.cov_runs
        if c.size:
            self._keep(j, P_post=bank.P[c], P_prior=out.P_prior[c], A_used=out.A_eff[c])
            if model.U is not None:
                self._keep(j, z_post=bank.x[c], z_prior=out.x_prior[c], U_used=model.U[c])
        if self.model_runs.size and np.any(self.model_steps == k):
            self._keep_model(int(np.nonzero(self.model_steps == k)[0][0]), model)

    def _keep(self, j: int, **arrays: np.ndarray) -> None:
        tl = self.x_post.shape[1]
        for name, a in arrays.items():
            if name not in self.cov:
                self.cov[name] = np.zeros((a.shape[0], tl) + a.shape[1:])
            self.cov[name][:, j] = a

    def _keep_model(self, i: int, model: ModelStep) -> None:
        m = self.model_runs
        a, b = model.A[m], model.B[m]
        if model.U is not None:  # the full-state model of the window, A = U^ A~ U^T
            u = model.U[m]
            a, b = u @ a @ u.transpose(0, 2, 1), u @ b
        if not self.models:
            k = self.model_steps.size
            self.models["A"] = np.full((m.size, k) + a.shape[1:], np.nan)
            self.models["B"] = np.full((m.size, k) + b.shape[1:], np.nan)
        self.models["A"][:, i], self.models["B"][:, i] = a, b

    def result(self, bank: FilterBank, tracker: RefreshTracker) -> FilterResult:
        """The recorded steps with the bank's final state as a :class:`FilterResult`.

        Parameters
        ----------
        bank : FilterBank
            The bank after the last step (final covariances, counters).
        tracker : RefreshTracker
            The refresh decisions (the threshold policy's thresholds).

        Returns
        -------
        FilterResult
        """
        c = self.cov
        return FilterResult(
            **self.per_step(),
            threshold=tracker.threshold,
            counters=bank.counters,
            cov_runs=self.cov_runs,
            P_post=c.get("P_post"),
            P_prior=c.get("P_prior"),
            A_used=c.get("A_used"),
            z_post=c.get("z_post"),
            z_prior=c.get("z_prior"),
            U_used=c.get("U_used"),
            model_runs=self.model_runs,
            model_steps=self.model_steps,
            A_models=self.models.get("A"),
            B_models=self.models.get("B"),
            Q_final=bank.Q,
            R_final=bank.R,
            P_final=bank.P,
        )


def nees(truth: np.ndarray, x: np.ndarray, p: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared e^T P^-1 e over the first n_t states.

    Parameters
    ----------
    truth : numpy.ndarray
        (B, n_t) true states.
    x, p : numpy.ndarray
        (B, n) posteriors and (B, n, n) their covariances (n >= n_t).

    Returns
    -------
    numpy.ndarray
        (B,); chi-square with n_t degrees of freedom for a consistent filter.
    """
    nt = truth.shape[1]
    e = truth - x[:, :nt]
    pt = p[:, :nt, :nt]
    try:
        return np.einsum("bi,bi->b", e, np.linalg.solve(pt, e[:, :, None])[..., 0])
    except np.linalg.LinAlgError:  # a singular P (noise-free sensors): NaN for that run
        out = np.full(e.shape[0], np.nan)
        for i in range(e.shape[0]):
            try:
                out[i] = e[i] @ np.linalg.solve(pt[i], e[i])
            except np.linalg.LinAlgError:
                pass
        return out


def _lift(u: np.ndarray, z: np.ndarray) -> np.ndarray:
    return (u @ z[:, :, None])[..., 0]
