"""The stretch of a sample's record a replay streams (:func:`load_stretch`), physical units.

A **batch-path stretch** (the default) starts at least one window before the sample's analysis
segment and ends inside it, more than the longest forecast horizon after its start: it is the
batch path's experiment with ``history_s`` = segment start - t0 and ``segment_s`` = t1 -
segment start, with the batch path's scalers and runs (:func:`replay_config`). **Any other
stretch** of the record gets the sample's standard scalers (its whole 40 s segment) and no
batch counterpart (:mod:`workbench.live.replay`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from workbench.baselines.settings import BaselineSettings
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
from workbench.estimate import EstimationConfig
from workbench.estimate.core import Batch, prepare_batch
from workbench.filters.settings import FilterSettings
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
        model=window,
        filters=(settings,),
        primary=settings.name,
        smoother=False,
        baseline=BaselineSettings.none(),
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
    need = (window.window + 1) * DT
    if not (t1 - t0 >= need):
        raise ConfigError(
            f"t0 = {t0:g} s and t1 = {t1:g} s leave no stretch longer than the warm-up "
            f"({need:g} s: one window of {window.window} samples and one filtered step)."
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
    out = _stretch_of(ds, p, sensors, score_from=window.window)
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
