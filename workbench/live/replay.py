"""Replaying a record through the streaming :class:`~workbench.live.Estimator`.

A replay streams a stretch [t0, t1) of one sample's record sample by sample, in physical
units, as a digital twin would receive it, and keeps running statistics against the truth
(which a replay knows). Two kinds of stretch:

* a **batch-path stretch** (the default): it starts at least one window before the sample's
  analysis segment and ends inside it, more than the longest forecast horizon after its start.
  It is the batch path's experiment with ``history_s`` = segment start - t0 and ``segment_s`` =
  t1 - segment start; the replay uses the batch path's scalers (fitted on the segment's
  measurements, a normalisation convention rather than a causal estimate), scores the
  analysis segment and can write the batch path's result dataset (:class:`ResultRecorder`),
  equal to :func:`workbench.estimate.estimate` with the one filter variant, no smoother and no
  physics baseline;
* **any other stretch** of the record: the same replay with the sample's standard scalers
  (its whole 40 s segment), scored from the first filtered step; it has no batch counterpart.

The stretches are loaded by :mod:`workbench.live.stretch`, the batch path's result recorded by
:mod:`workbench.live.recorder`; this module streams a stretch (:func:`replay`) and keeps the
running statistics (:class:`LiveStats`).
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from workbench.data import DT, STATES
from workbench.estimate import N_DISP
from workbench.filters.settings import FilterSettings
from workbench.live.estimator import Estimator
from workbench.live.recorder import ResultRecorder
from workbench.live.stretch import (
    HISTORY_S,
    Stretch,
    input_scaler,
    load_stretch,
    replay_config,
)
from workbench.models.windowed import WindowConfig

__all__ = [
    "HISTORY_S",
    "LiveStats",
    "ResultRecorder",
    "Stretch",
    "estimator_for",
    "input_scaler",
    "load_stretch",
    "replay",
    "replay_config",
]


def estimator_for(stretch: Stretch, window: WindowConfig, settings: FilterSettings) -> Estimator:
    """The streaming estimator of a replay (the stretch's noise, scalers and calibration).

    Parameters
    ----------
    stretch : Stretch
        The replayed stretch.
    window : WindowConfig
        W-DMD settings.
    settings : FilterSettings
        The filter variant.

    Returns
    -------
    Estimator
    """
    return Estimator(
        stretch.noise_std,
        window,
        settings,
        scaler=stretch.scaler,
        input_scaler=stretch.input_scaler,
        dt=DT,
        calibration_end=stretch.calibration_end,
    )


@dataclass
class LiveStats:
    """Running statistics of a replay (what the live view shows).

    Errors are against the truth, physical units, over the scored steps (``score_from`` on);
    the filter statistics over the same steps; latency over the filtered steps (k >= L), of
    the :meth:`Estimator.step` call alone. With ``realtime``, ``overruns`` counts the steps
    that ended after the next sample was due, ``max_lag`` how late a sample was taken and
    ``slack`` the time left before the next sample after the latest step.

    Parameters
    ----------
    stretch : Stretch
        The replayed stretch.
    warm_up : int
        Window length L (the first filtered step).
    """

    stretch: Stretch
    warm_up: int
    k: int = -1
    refreshes: int = 0
    lam: float = 1.0
    nis: float = float("nan")
    n_scored: int = 0
    start_latency: float = float("nan")
    overruns: int = 0
    max_lag: float = 0.0
    slack: float = float("inf")
    wall_s: float = 0.0
    realtime: bool = False
    interrupted: bool = False
    _sums: dict = field(default_factory=dict, init=False, repr=False)
    _lat: np.ndarray = field(default_factory=lambda: np.zeros(0), init=False, repr=False)
    _n_lat: int = field(default=0, init=False, repr=False)

    def __post_init__(self) -> None:
        n = len(STATES)
        self._sums = {
            "est": np.zeros(n),
            "meas": np.zeros(n),
            "n_est": np.zeros(n, int),
            "n_meas": np.zeros(n, int),
            "lam": 0.0,
            "nis": 0.0,
            "n_nis": 0,
        }
        self._lat = np.zeros(max(self.stretch.n_steps - self.warm_up, 0))

    def add(self, k: int, x_hat: np.ndarray, info, seconds: float) -> None:
        """Account for step k.

        Parameters
        ----------
        k : int
            Step index.
        x_hat : numpy.ndarray
            (16,) the estimate, physical units.
        info : StepInfo
            What the step did (:attr:`Estimator.info`).
        seconds : float
            Wall time of the ``Estimator.step`` call.
        """
        self.k = k
        if k == self.warm_up - 1:
            self.start_latency = seconds
        elif k >= self.warm_up:
            self._lat[self._n_lat] = seconds
            self._n_lat += 1
            self.lam, self.nis = info.lam, info.nis / max(info.n_obs, 1)
        if k >= self.stretch.score_from:
            self._score(k, x_hat, info)

    def _score(self, k: int, x_hat: np.ndarray, info) -> None:
        s, truth, y = self._sums, self.stretch.truth[k], self.stretch.y[k]
        for key, est in (("est", x_hat), ("meas", y)):
            e2 = (est - truth) ** 2
            ok = np.isfinite(e2)
            s[key][ok] += e2[ok]
            s[f"n_{key}"] += ok
        self.n_scored += 1
        self.refreshes += int(info.refreshed)
        s["lam"] += info.lam
        if np.isfinite(self.nis):
            s["nis"] += self.nis
            s["n_nis"] += 1

    @property
    def scoring(self) -> bool:
        """Whether the scored steps have begun."""
        return self.n_scored > 0

    def rmse(self) -> tuple[np.ndarray, np.ndarray]:
        """Running RMSE per channel of the estimate and of the raw sensors, physical units.

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            (16,) each; NaN before the scored steps begin.
        """
        s = self._sums
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.sqrt(s["est"] / s["n_est"]), np.sqrt(s["meas"] / s["n_meas"])

    def ratio(self) -> float:
        """Kalman/Measure: overall RMSE over the displacements (scaled), as the result file.

        Returns
        -------
        float
            NaN before the scored steps begin.
        """
        s, std2 = self._sums, self.stretch.scaler.std[:N_DISP] ** 2
        d = slice(0, N_DISP)
        with np.errstate(invalid="ignore", divide="ignore"):
            est = np.sum(s["est"][d] / std2) / np.sum(s["n_est"][d])
            meas = np.sum(s["meas"][d] / std2) / np.sum(s["n_meas"][d])
            return float(np.sqrt(est / meas))

    def lam_mean(self) -> float:
        """Mean fading factor over the scored steps.

        Returns
        -------
        float
        """
        return self._sums["lam"] / self.n_scored if self.n_scored else float("nan")

    def nis_mean(self) -> float:
        """Mean NIS per observed row over the scored steps (1 for a consistent filter).

        Returns
        -------
        float
        """
        s = self._sums
        return s["nis"] / s["n_nis"] if s["n_nis"] else float("nan")

    def latency_ms(self, q: float | list[float]) -> np.ndarray:
        """Percentiles of the per-step latency, ms.

        Parameters
        ----------
        q : float or list of float
            Percentiles (0-100).

        Returns
        -------
        numpy.ndarray
            NaN before the first filtered step.
        """
        if self._n_lat == 0:
            return np.full(np.shape(q), np.nan)
        return np.percentile(self._lat[: self._n_lat], q) * 1e3

    @property
    def n_latency(self) -> int:
        """Filtered steps timed."""
        return self._n_lat

    def load(self) -> float:
        """The machine's 1-minute load average.

        Returns
        -------
        float
        """
        return os.getloadavg()[0]


def replay(
    stretch: Stretch,
    est: Estimator,
    *,
    realtime: bool = False,
    view: Callable[[LiveStats], None] | None = None,
    recorder: ResultRecorder | None = None,
    clock: Callable[[], float] = time.perf_counter,
    sleep: Callable[[float], None] = time.sleep,
) -> LiveStats:
    """Stream the stretch through the estimator, sample by sample.

    Ctrl-C stops the replay between two statistics updates: the statistics so far are
    returned with ``interrupted`` set (the recorder is then incomplete).

    Parameters
    ----------
    stretch : Stretch
        What to replay.
    est : Estimator
        A fresh estimator (:func:`estimator_for`).
    realtime : bool
        Pace the samples at the record's rate: sample k is taken at ``k dt`` after the start
        (the loop sleeps to the wall clock); a step that ends after the next sample is due
        is an overrun.
    view : callable, optional
        ``view(stats)`` after every step (the view throttles itself; not timed).
    recorder : ResultRecorder, optional
        Records the batch path's result.
    clock, sleep : callable
        Wall clock and sleep (tests replace them).

    Returns
    -------
    LiveStats
    """
    stats = LiveStats(stretch, est.window.window, realtime=realtime)
    y, u = stretch.y, stretch.u
    t_start = clock()
    try:
        for k in range(stretch.n_steps):
            if realtime:
                _pace(stats, t_start + k * DT, clock, sleep)
            tic = time.perf_counter()
            x_hat, _ = est.step(y[k], u[k])
            stats.add(k, x_hat, est.info, time.perf_counter() - tic)
            if realtime:
                stats.slack = t_start + (k + 1) * DT - clock()
                stats.overruns += stats.slack < 0
            if recorder is not None:
                recorder.step(k, est)
            if view is not None:
                view(stats)
    except KeyboardInterrupt:
        stats.interrupted = True
    stats.wall_s = clock() - t_start
    return stats


def _pace(stats: LiveStats, due: float, clock, sleep) -> None:
    """Sleep until sample time ``due``; note how late it is taken when behind."""
    now = clock()
    if now < due:
        sleep(due - now)
    else:
        stats.max_lag = max(stats.max_lag, now - due)
