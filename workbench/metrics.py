"""Metrics of method.md §8: RMSE per state and overall, error shares, forecast skill.

All functions take arrays with time on the second-to-last axis and states on the last, in the
scaled units of method.md §1 unless said otherwise. Overall RMSE is reported over the 8
displacement channels (the paper's Table 4 "Overall", comparable with its Table 3) and over
all 16 states. Error shares are squared-error shares over the 8 displacement channels (the
paper's "34.6 %" for TTDspFA is not reproducible from its own Table 4, which gives 42.9 %).
"""

from __future__ import annotations

import numpy as np

from workbench.models.dmdc import predict
from workbench.models.frequency import FrequencyCheck, frequency_check

__all__ = [
    "FrequencyCheck",
    "error_share",
    "forecast_skill",
    "frequency_check",
    "overall_rmse",
    "rmse",
]


def rmse(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """RMSE per state: sqrt(mean_t (x_true - x_est)^2), NaN-aware over time.

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.

    Returns
    -------
    numpy.ndarray
        (..., n).
    """
    err = (np.asarray(estimate) - np.asarray(truth)) ** 2
    cnt = np.isfinite(err).sum(axis=-2)
    tot = np.nansum(err, axis=-2)
    return np.sqrt(np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan))


def overall_rmse(
    estimate: np.ndarray, truth: np.ndarray, channels: np.ndarray | slice
) -> np.ndarray:
    """Overall RMSE over a set of channels: sqrt(mean over time and those channels).

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.
    channels : numpy.ndarray or slice
        Which states (e.g. the 8 displacement channels).

    Returns
    -------
    numpy.ndarray
        (...,); NaN where no channel has a finite value (nothing to average).
    """
    err = (np.asarray(estimate)[..., channels] - np.asarray(truth)[..., channels]) ** 2
    cnt = np.isfinite(err).sum(axis=(-2, -1))
    tot = np.nansum(err, axis=(-2, -1))
    return np.sqrt(np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan))


def error_share(
    estimate: np.ndarray, truth: np.ndarray, channels: np.ndarray | slice
) -> np.ndarray:
    """Squared-error share of each channel in the total over ``channels``.

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.
    channels : numpy.ndarray or slice
        Channels over which the shares sum to 1.

    Returns
    -------
    numpy.ndarray
        (..., len(channels)); NaN where the total is zero (an exact estimate has no shares).
    """
    sq = np.nansum(
        (np.asarray(estimate)[..., channels] - np.asarray(truth)[..., channels]) ** 2, axis=-2
    )
    tot = sq.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(tot > 0, sq / np.where(tot > 0, tot, 1.0), np.nan)


def forecast_skill(
    models: list,
    x_start: np.ndarray,
    inputs: np.ndarray,
    truth: np.ndarray,
    starts: np.ndarray,
    horizons: np.ndarray,
    channels: int | None = None,
) -> np.ndarray:
    """Relative forecast error ||X^ - X||_F / ||X||_F (percent) of free-run forecasts.

    Parameters
    ----------
    models : list
        One :class:`~workbench.models.dmdc.DMDcModel`-like object (attributes ``A``, ``B``,
        ``n``, ``m``) per start: the model in force at that step.
    x_start : numpy.ndarray
        (S, n) initial states of the forecasts (the filter's posteriors at the starts).
    inputs : numpy.ndarray
        (T, m) known inputs u_k (drive step k -> k + 1).
    truth : numpy.ndarray
        (T, n) true states.
    starts : numpy.ndarray
        (S,) start steps; each forecast covers start + 1 .. start + max(horizons).
    horizons : numpy.ndarray
        Horizons in steps.
    channels : int, optional
        Score only the first ``channels`` states (a delay-embedded model scores its current
        block, not the delayed copies; default: all).

    Returns
    -------
    numpy.ndarray
        (len(horizons),) mean over starts of the relative error in percent.
    """
    hmax = int(np.max(horizons))
    out = np.zeros((len(starts), len(horizons)))
    with np.errstate(over="ignore", invalid="ignore"):  # unstable models diverge: inf is honest
        for i, (mdl, k) in enumerate(zip(models, starts, strict=True)):
            xs = predict(mdl, x_start[i], inputs[k : k + hmax].T)[:, 1:].T  # (hmax, n)
            ref = truth[k + 1 : k + 1 + hmax]
            if channels is not None:
                xs, ref = xs[:, :channels], ref[:, :channels]
            for j, h in enumerate(horizons):
                d = xs[:h] - ref[:h]
                out[i, j] = 100.0 * np.sqrt(np.sum(d * d)) / np.linalg.norm(ref[:h])
        return out.mean(axis=0)
