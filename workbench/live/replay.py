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
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from workbench.data import (
    DT,
    STATES,
    SensorModel,
    check_frozen,
    get_sample,
    input_matrix,
    load_sample,
    state_matrix,
)
from workbench.data.prepared import Prepared, prepare
from workbench.data.sensors import Scaler
from workbench.errors import ConfigError, DataError
from workbench.estimate import N_DISP, EstimationConfig
from workbench.estimate.core import Batch, assemble, forecast_starts, prepare_batch
from workbench.filters.engine import FilterResult, nees
from workbench.filters.settings import FilterSettings
from workbench.live.estimator import Estimator
from workbench.models.windowed import WindowConfig

#: Seconds of record before the analysis segment in a default replay (the batch path's).
HISTORY_S = EstimationConfig().history_s


@dataclass
class Stretch:
    """The part of a sample's record a replay streams, physical units.

    Attributes
    ----------
    sample : str
        Sample id.
    time : numpy.ndarray
        (T,) time of each sample, s.
    y, u, truth : numpy.ndarray
        (T, 16) measurements (NaN where missing), (T, m) inputs, (T, 16) true states.
    noise_std : numpy.ndarray
        (16,) sensor noise standard deviation of each channel (the filter's R).
    scaler, input_scaler : Scaler
        State and input scaling handed to the estimator.
    units : list of str
        Unit of each state.
    score_from : int
        First scored step: the analysis segment's first step (batch-path stretch), else the
        first filtered step.
    calibration_end : int or None
        Step at which the threshold policy's calibration ends (None: the estimator's default).
    batch, config : Batch, EstimationConfig or None
        The batch path's runs and settings of the same stretch (None: no batch counterpart).
    why_not : str
        Why the stretch has no batch counterpart ("" when it has one).
    """

    sample: str
    time: np.ndarray
    y: np.ndarray
    u: np.ndarray
    truth: np.ndarray
    noise_std: np.ndarray
    scaler: Scaler
    input_scaler: Scaler
    units: list[str]
    score_from: int
    calibration_end: int | None = None
    batch: Batch | None = None
    config: EstimationConfig | None = None
    why_not: str = ""

    @property
    def n_steps(self) -> int:
        """Samples in the stretch."""
        return self.time.size


def replay_config(
    window: WindowConfig, settings: FilterSettings, history_s: float, segment_s: float
) -> EstimationConfig:
    """The batch path's settings of a replay: one filter variant, no smoother, no baselines.

    Parameters
    ----------
    window : WindowConfig
        W-DMD settings.
    settings : FilterSettings
        The filter variant (the primary).
    history_s, segment_s : float
        Record before the analysis segment and segment length, s.

    Returns
    -------
    EstimationConfig

    Raises
    ------
    ConfigError
        If the stretch is not one the batch path can run (e.g. less history than a window).
    """
    return EstimationConfig(
        window=window,
        filters=(settings,),
        primary=settings.name,
        smoother=False,
        physics=False,
        naive=False,
        history_s=history_s,
        segment_s=segment_s,
    )


def load_stretch(
    sample: str,
    window: WindowConfig,
    settings: FilterSettings,
    *,
    t0: float | None = None,
    t1: float | None = None,
    source=None,
    sensors: SensorModel | None = None,
    batch_only: bool = False,
) -> Stretch:
    """Load the stretch [t0, t1) of a sample's record for a replay (module docstring).

    Parameters
    ----------
    sample : str
        Sample id (``"S5"``).
    window : WindowConfig
        W-DMD settings.
    settings : FilterSettings
        The filter variant.
    t0, t1 : float, optional
        Start and end of the stretch in record time, s (default: the analysis segment with
        the batch path's 20 s of history before it).
    source : BuiltinSource or OpenFASTSource, optional
        Data source (default: the built-in simulator).
    sensors : SensorModel, optional
        Sensor model (default: sigma = 0.5 normalized on every state).
    batch_only : bool
        Refuse a stretch without a batch counterpart (before loading anything).

    Returns
    -------
    Stretch

    Raises
    ------
    DataError
        Unknown sample, or t0/t1 outside the record.
    ConfigError
        An empty or too short stretch, a sensor layout without every state, or (with
        ``batch_only``) a stretch the batch path cannot run.
    """
    smp = get_sample(sample)
    sensors = sensors or SensorModel()
    if len(sensors.measured) < len(STATES):
        raise ConfigError("the live estimator identifies from measurements of every state.")
    t0 = smp.t_start - HISTORY_S if t0 is None else float(t0)
    t1 = smp.t_end if t1 is None else float(t1)
    need = (window.length + 1) * DT
    if not (t1 - t0 >= need):
        raise ConfigError(
            f"t0 = {t0:g} s and t1 = {t1:g} s leave no stretch longer than the warm-up "
            f"({need:g} s: one window of {window.length} samples and one filtered step)."
        )
    try:
        cfg = replay_config(window, settings, smp.t_start - t0, t1 - smp.t_start)
    except ConfigError as exc:
        why = f"with t0 = {t0:g} s and t1 = {t1:g} s, {exc}"
        if batch_only:
            raise ConfigError(
                "a result file covers the analysis segment of a stretch the batch path can "
                f"run: {why}"
            ) from None
        return _record_stretch(smp, t0, t1, window, source, sensors, why)
    return _batch_stretch(smp, cfg, t0, source, sensors)


def _batch_stretch(smp, cfg: EstimationConfig, t0: float, source, sensors) -> Stretch:
    """The batch path's stretch: its runs, scalers and segment."""
    batch, _ = prepare_batch([smp.sample], cfg, source, sensors, lambda _msg: None)
    p = batch.preps[0]
    if batch.seg_start < int(round(cfg.history_s / DT)):  # the history was cut at the start
        raise DataError(
            f"t0 = {t0:g} s is outside the record, which starts at "
            f"{float(p.ds['time'].values[0]):g} s."
        )
    out = _stretch_of(p.ds, p, sensors, score_from=batch.seg_start)
    out.calibration_end, out.batch, out.config = batch.seg_start, batch, cfg
    return out


def _record_stretch(smp, t0, t1, window, source, sensors, why: str) -> Stretch:
    """Any other stretch of the record, with the sample's standard scalers."""
    full = load_sample(smp, source=source, sensors=sensors, span="record")
    t = full["time"].values
    if t0 < t[0] - DT / 2 or t1 > t[-1] + 1.5 * DT:
        raise DataError(
            f"t0 = {t0:g} s and t1 = {t1:g} s must lie within the record "
            f"({t[0]:g}-{t[-1] + DT:g} s)."
        )
    p = prepare(smp.sample, sensors=sensors, history_s=HISTORY_S, record=full)
    i0, i1 = int(round((t0 - t[0]) / DT)), int(round((t1 - t[0]) / DT))
    ds = full.isel(time=slice(i0, i1))
    check_frozen(ds)
    out = _stretch_of(ds, p, sensors, score_from=window.length)
    out.why_not = why
    return out


def _stretch_of(ds: xr.Dataset, p: Prepared, sensors: SensorModel, score_from: int) -> Stretch:
    """Physical arrays of ``ds`` with the scalers of the prepared sample ``p``."""
    return Stretch(
        sample=p.sample,
        time=ds["time"].values,
        y=state_matrix(ds, "measurement"),
        u=input_matrix(ds),
        truth=state_matrix(ds, "truth"),
        noise_std=np.array([ds[f"{s}_meas"].attrs["noise_std"] for s in sensors.measured]),
        scaler=p.scaler,
        input_scaler=input_scaler(p),
        units=[str(ds[s].attrs.get("units", "")) for s in STATES],
        score_from=score_from,
    )


def input_scaler(p: Prepared) -> Scaler:
    """The input scaling of :func:`~workbench.data.prepared.prepare` (segment statistics).

    Parameters
    ----------
    p : Prepared
        The prepared sample.

    Returns
    -------
    Scaler
        Mean and standard deviation of each input over the segment (a constant input
        keeps std 1), so that ``transform(u)`` is the batch path's scaled input.
    """
    u = input_matrix(p.ds)[p.seg]
    um, ustd = u.mean(axis=0), u.std(axis=0)
    return Scaler(um, np.where(ustd > 1e-12 * np.maximum(1.0, np.abs(um)), ustd, 1.0))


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


class ResultRecorder:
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
        self.first = self.batch.seg_start
        tl, n, m = stretch.n_steps - self.first, len(STATES), self.batch.inputs.shape[2]
        self.x_post = np.full((1, tl, n), np.nan)
        self.x_prior = np.full((1, tl, n), np.nan)
        self.lam, self.nis = np.ones((1, tl)), np.full((1, tl), np.nan)
        self.n_obs, self.refreshed = np.zeros((1, tl), int), np.zeros((1, tl), bool)
        self.ferr = np.full((1, tl), np.nan)
        self.p_diag = np.full((1, tl, n), np.nan)
        self.nees = np.full((1, tl), np.nan)
        self.q_scale, self.r_scale = np.ones((1, tl)), np.ones((1, tl))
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
            first=self.first,
            x_post=self.x_post,
            x_prior=self.x_prior,
            lam=self.lam,
            nis=self.nis,
            n_obs=self.n_obs,
            p_diag=self.p_diag,
            nees=self.nees,
            refreshed=self.refreshed,
            forecast_error=self.ferr,
            threshold=np.array(est.tracker.threshold, float),
            counters={k: v.copy() for k, v in bank.counters.items()},
            q_scale=self.q_scale,
            r_scale=self.r_scale,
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
    stats = LiveStats(stretch, est.window.length, realtime=realtime)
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
