"""The batch path's result of a live replay, recorded step by step (:class:`ResultRecorder`)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.data import STATES
from workbench.errors import ConfigError
from workbench.estimate.core import assemble, forecast_starts
from workbench.filters.recorder import FilterResult, StepArrays, nees
from workbench.live.estimator import Estimator
from workbench.live.stretch import Stretch


class ResultRecorder(StepArrays):
    """What the batch path records (:func:`~workbench.filters.run_filters`), step by step.

    From the analysis segment's first step: posteriors and priors (scaled), lambda, NIS,
    observed rows, refreshes, the threshold policy's forecast errors, and the models in
    force at the forecast starts + 1 (forecast skill). :meth:`dataset` is the batch path's
    result dataset (:func:`workbench.estimate.core.assemble`).

    Parameters
    ----------
    stretch : Stretch
        A batch-path stretch (``stretch.batch`` set).
    """

    def __init__(self, stretch: Stretch) -> None:
        if stretch.batch is None or stretch.config is None:
            raise ConfigError(f"this stretch has no batch counterpart: {stretch.why_not}")
        self.batch, self.cfg = stretch.batch, stretch.config
        first = self.batch.seg_start
        n, m = len(STATES), self.batch.inputs.shape[2]
        super().__init__(1, stretch.n_steps - first, n, first)
        self.truth = self.batch.preps[0].xs if self.cfg.diagnostics else None
        self.model_steps = forecast_starts(self.batch, self.cfg) + 1
        self._model_at = {int(k): i for i, k in enumerate(self.model_steps)}
        self.a_models = np.full((1, self.model_steps.size, n, n), np.nan)
        self.b_models = np.full((1, self.model_steps.size, n, m), np.nan)

    def step(self, k: int, est: Estimator) -> None:
        """Record step k of the estimator (call right after ``est.step``).

        Parameters
        ----------
        k : int
            The step just taken.
        est : Estimator
            The estimator.
        """
        j = k - self.first
        if j >= 1:  # step k observed the forecast that started at k - 1
            self.ferr[0, j - 1] = est.tracker.forecast_error[0]
        if j < 0:
            return
        info = est.info
        self.x_post[0, j] = est.bank.x[0]
        self.p_diag[0, j] = np.diagonal(est.bank.P[0])
        if self.truth is not None:
            self.nees[0, j] = nees(self.truth[k][None], est.bank.x, est.bank.P)[0]
        self.x_prior[0, j] = est.scaler.transform(info.x_prior)
        self.lam[0, j], self.nis[0, j], self.n_obs[0, j] = info.lam, info.nis, info.n_obs
        self.refreshed[0, j] = info.refreshed
        self.q_scale[0, j], self.r_scale[0, j] = est.bank.q_scale[0], est.bank.r_scale[0]
        i = self._model_at.get(k)
        if i is not None:
            self.a_models[0, i], self.b_models[0, i] = est.model.A[0], est.model.B[0]

    def result(self, est: Estimator) -> FilterResult:
        """The recorded steps as the batch path's :class:`FilterResult` (one run).

        Parameters
        ----------
        est : Estimator
            The estimator (final covariances, counters, threshold).

        Returns
        -------
        FilterResult
        """
        bank = est.bank
        return FilterResult(
            **self.per_step(),
            threshold=np.array(est.tracker.threshold, float),
            counters={k: v.copy() for k, v in bank.counters.items()},
            model_runs=np.zeros(1, int) if self.cfg.diagnostics else np.zeros(0, int),
            model_steps=self.model_steps,
            A_models=self.a_models,
            B_models=self.b_models,
            Q_final=bank.Q,
            R_final=bank.R,
            P_final=bank.P,
        )

    def dataset(self, est: Estimator) -> xr.Dataset:
        """The batch path's result dataset of the replay.

        Parameters
        ----------
        est : Estimator
            The estimator after the last step.

        Returns
        -------
        xarray.Dataset
            Estimators measure, dmd_prior, the filter and its prior (scaled units), with
            scores, diagnostics and settings as :func:`workbench.estimate.estimate` writes.
        """
        return assemble(self.batch, self.cfg, self.result(est), moved=est.source.moved)
