"""Stuck and flat sensors: channels that stop carrying a signal are detected, never estimated.

Two faults look like data but are not:

* a *flat* channel, constant over the data a statistic is taken on. Its standard deviation is
  not exactly 0 when the constant is not representable in binary (0.1 gives about 1e-17), so
  "std == 0" misses it. :func:`flat_channels` compares the std with the channel's magnitude
  instead: flat means ``std <= FLAT_RTOL * |mean|`` (1e-9; a constant's rounding error is
  about 1e-16 |mean|, a real FOWT channel varies by far more than 1e-9 of its mean);
* a *frozen* stretch: a sensor that sticks part-way and repeats one value while the motion
  goes on. :func:`frozen_runs` finds the longest run of consecutive values that are equal to
  within ``FROZEN_RTOL`` (1e-12) of their magnitude, and :func:`check_frozen` refuses a
  run of ``FROZEN_MIN_S`` (10 s, 400 samples at 40 Hz) or longer.

Why 10 s. Healthy data repeat values too. Measured with exact equality on the 16 states of
the shared IEA-15 OpenFAST runs (DLC1-DLC8, 1800 s each, ``.outb`` files stored as 16-bit
integers, read by :func:`workbench.data.openfast.read_openfast`), the longest runs over a whole
record are 46 samples (1.15 s, PtfmSway of DLC5), 44 (PtfmYaw, DLC8), 33 (PtfmRoll, DLC5),
21 (PtfmSurge), 16 (PtfmPitch, RotSpeed, TTDspFA_dot); the roll, pitch and yaw rates never
repeat. Over the paper's 32 analysis windows the longest is 40 samples (PtfmSway) with the
default 20 s of history, 43 with the longest history of the configurations (630 s). The same
runs written with OpenFAST's default text format ``ES10.3E2`` (4 significant digits) repeat
for up to 153 samples (3.8 s, PtfmSurge near a turning point of its slow drift). The built-in
simulator (float64) never repeats a state exactly for more than 2 samples; within FROZEN_RTOL
its longest run over a whole record is 60 samples (PtfmSway of DLC7, which hardly moves in
head seas) and over the 32 analysis windows 1. 10 s is thus 8.7 times the longest healthy
run of the binary files and 2.6 times that of a 4-digit text export; a stuck sensor of 10 s
or more is caught, a shorter one is not.

Which data. The check covers the 16 truth channels (the clean record) and the measurement
channels ``<state>_meas`` over exactly the stretch the estimator uses: the analysis segment
and its history window (:func:`check_frozen` on the prepared dataset). The sensor model adds
noise to the truth, so a stuck truth channel gives a measurement that is noisy on top of a
frozen signal; it is detected on the truth, before the noise, and the truth cannot then be
the reference of any metric. A measurement is itself frozen only where the sensor adds no
noise. NaN (a sensor dropout) is missing data, not frozen data: it never counts as a
repeat, it ends a run. The inputs (wave elevation, hub wind) are not checked: a steady wind
is constant by design.

A file downsampled by a polyphase filter with ``up > 1`` (100 Hz or 50 Hz OpenFAST outputs)
turns a frozen stretch into a pattern that repeats every ``up`` samples; the record's
``resample_period`` attribute gives that period and the check compares samples that far apart.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import xarray as xr

from workbench.data.schema import DT, STATES, measurement_name
from workbench.errors import DataError

__all__ = [
    "FLAT_RTOL",
    "FROZEN_MIN_S",
    "FROZEN_RTOL",
    "check_flat",
    "check_frozen",
    "flat_channels",
    "frozen_runs",
]

#: Relative std below which a channel is flat: std <= FLAT_RTOL * |mean|.
FLAT_RTOL = 1e-9
#: Relative tolerance of "the same value": |x[k + p] - x[k]| <= FROZEN_RTOL * max(|x[k]|, ...).
FROZEN_RTOL = 1e-12
#: Shortest frozen stretch refused, s (400 samples at 40 Hz).
FROZEN_MIN_S = 10.0


def flat_channels(mean: np.ndarray, std: np.ndarray, rtol: float = FLAT_RTOL) -> np.ndarray:
    """Which channels are flat (or have no finite values), given their mean and std.

    Parameters
    ----------
    mean : numpy.ndarray
        Mean per channel, shape (n,).
    std : numpy.ndarray
        Standard deviation per channel, shape (n,).
    rtol : float
        Flat means ``std <= rtol * |mean|``; a std of exactly 0 is flat at any mean.

    Returns
    -------
    numpy.ndarray
        Boolean mask (n,): True where the channel is flat or its statistics are not finite.
    """
    mean, std = np.asarray(mean, float), np.asarray(std, float)
    with np.errstate(invalid="ignore"):
        return ~np.isfinite(std) | ~np.isfinite(mean) | (std <= rtol * np.abs(mean))


def frozen_runs(
    x: np.ndarray, *, rtol: float = FROZEN_RTOL, period: int = 1
) -> tuple[np.ndarray, np.ndarray]:
    """The longest frozen stretch of every column of an (N, n) array, vectorised.

    Sample k repeats when ``|x[k + period] - x[k]| <= rtol * max(|x[k]|, |x[k + period]|)``;
    a comparison with NaN is False, so missing data never forms a run.

    Parameters
    ----------
    x : numpy.ndarray
        Signals, shape (N, n).
    rtol : float
        Relative tolerance of a repeat.
    period : int
        Compare samples this far apart (1; the resampling period of a polyphase-resampled
        file).

    Returns
    -------
    start : numpy.ndarray
        Index of the first sample of each column's longest stretch, shape (n,).
    length : numpy.ndarray
        Its length in samples, shape (n,); ``period`` where nothing repeats, N for a column
        that never changes.
    """
    x = np.asarray(x, float)
    n_t, n = x.shape
    if n_t < 2:
        return np.zeros(n, int), np.full(n, n_t)
    p = max(1, min(int(period), n_t - 1))
    a, b = x[:-p], x[p:]
    with np.errstate(invalid="ignore"):
        same = np.abs(b - a) <= rtol * np.maximum(np.abs(a), np.abs(b))
    k = np.arange(same.shape[0])[:, None]
    last_break = np.maximum.accumulate(np.where(same, -1, k), axis=0)
    steps = k - last_break  # repeats in a row ending at step k
    end = np.argmax(steps, axis=0)
    n_steps = steps[end, np.arange(n)]
    return end - n_steps + 1, n_steps + p


def _fmt_s(t: float) -> str:
    return np.format_float_positional(round(float(t), 3), trim="0")


def _channels(ds: xr.Dataset) -> tuple[list[str], np.ndarray]:
    names = list(STATES) + [measurement_name(s) for s in STATES if measurement_name(s) in ds]
    return names, np.column_stack([ds[n].values for n in names])


def check_frozen(
    ds: xr.Dataset,
    *,
    where: str | None = None,
    min_s: float = FROZEN_MIN_S,
    rtol: float = FROZEN_RTOL,
) -> None:
    """Refuse a record (or prepared segment) with a stuck sensor.

    Every truth channel of :data:`~workbench.data.schema.STATES` and every measurement
    channel ``<state>_meas`` present is searched for a frozen stretch (see the module
    docstring) of ``min_s`` seconds or more; the check covers the whole of ``ds``, so pass
    exactly the stretch an estimation uses (analysis segment and history).

    Parameters
    ----------
    ds : xarray.Dataset
        Record or segment at 40 Hz. Its attribute ``resample_period`` (default 1) sets the
        lag of the comparison.
    where : str, optional
        How to name the data in the message; default ``"sample <sample> (<dlc>)"`` from the
        attributes.
    min_s : float
        Shortest frozen stretch refused, s.
    rtol : float
        Relative tolerance of a repeated value.

    Raises
    ------
    DataError
        One sentence naming the channel with the longest frozen stretch, its value and
        time span, e.g. "channel 'PtfmPitch' is frozen at 0.1 from 1400.0 s to 1430.0 s
        (1200 samples) in sample S5 (DLC2); a stuck sensor cannot be used as the truth." A
        truth channel constant over all of ``ds`` is named as such (a stuck sensor or a
        disabled degree of freedom of the simulation); a measurement channel's sentence
        says that its measurements cannot be filtered.
    """
    names, x = _channels(ds)
    period = int(ds.attrs.get("resample_period", 1))
    start, length = frozen_runs(x, rtol=rtol, period=period)
    min_len = max(2, int(round(min_s / DT)))
    if not np.any(length >= min_len):
        return
    j = int(np.argmax(length))
    where = where or f"sample {ds.attrs.get('sample', '?')} ({ds.attrs.get('dlc', '?')})"
    raise DataError(
        _frozen_sentence(names[j], x[:, j], ds["time"].values, start[j], length[j], where)
    )


def _frozen_sentence(
    name: str, x: np.ndarray, t: np.ndarray, i0: int, n_run: int, where: str
) -> str:
    value = float(np.mean(x[i0 : i0 + n_run]))  # a resampler's ripple averaged out
    span = f"{_fmt_s(t[i0])} s to {_fmt_s(t[i0 + n_run - 1] + DT)} s ({n_run} samples)"
    if name not in STATES:
        return (
            f"channel {name!r} is frozen at {value:.6g} from {span} in {where}; a stuck "
            "sensor's measurements cannot be filtered."
        )
    if n_run == x.size:
        return (
            f"channel {name!r} is constant at {value:.6g} over all of {where}, {span}; a stuck "
            "sensor or a disabled degree of freedom cannot be used as the truth."
        )
    return (
        f"channel {name!r} is frozen at {value:.6g} from {span} in {where}; a stuck sensor "
        "cannot be used as the truth."
    )


def check_flat(
    y: np.ndarray, names: Sequence[str] = STATES, *, where: str = "the analysis segment"
) -> tuple[np.ndarray, np.ndarray]:
    """Mean and std per channel of an (N, n) array, refusing a flat channel.

    Parameters
    ----------
    y : numpy.ndarray
        Data, shape (N, n); NaN ignored.
    names : sequence of str
        Channel names, for the message.
    where : str
        How to name the data in the message.

    Returns
    -------
    mean, std : numpy.ndarray
        Shape (n,) each.

    Raises
    ------
    DataError
        If a channel has no finite values or is flat (:func:`flat_channels`).
    """
    y = np.asarray(y, float)
    with np.errstate(all="ignore"):
        mean = np.nanmean(y, axis=0)
        std = np.nanstd(y, axis=0)
    bad = flat_channels(mean, std)
    if bad.any():
        j = int(np.argmax(bad))
        what = f"constant at {mean[j]:.6g}" if np.isfinite(mean[j]) else "without finite values"
        raise DataError(
            f"cannot scale channel {names[j]!r}: it is {what} in {where} (std {std[j]:.3g}); "
            "a stuck or flat sensor carries no signal."
        )
    return mean, std
