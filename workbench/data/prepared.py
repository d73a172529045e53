"""One sample made ready for estimation: the stretch used, scaled (method.md §1).

:func:`prepare` loads a sample's record, keeps the analysis segment and the history before it
that windows, warm-up and calibration need (nothing else of the record stays alive), refuses
stuck sensors over exactly that stretch, and scales truth, measurements and inputs with one
:class:`~workbench.data.sensors.Scaler` per kind:

* states: fitted on the noisy measurements of the segment (a normalisation convention for
  reporting, as the paper's, not a causal estimate); unmeasured states by their truth;
* inputs: by their segment statistics (a constant input keeps std 1), optionally with delayed
  copies as extra regressors (an FIR input).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import xarray as xr

from workbench.data import (
    DT,
    STATES,
    SensorModel,
    input_matrix,
    load_sample,
    state_matrix,
)
from workbench.data.checks import check_frozen
from workbench.data.schema import INPUTS
from workbench.data.sensors import Scaler
from workbench.errors import ConfigError, DataError


@dataclass
class Prepared:
    """A sample's stretch of record, scaled.

    Attributes
    ----------
    sample : str
        Sample id.
    ds : xarray.Dataset
        The stretch (history + segment) of the record, with measurements.
    seg : numpy.ndarray
        (T,) bool, the analysis segment.
    scaler : Scaler
        State scaling (16 channels).
    xs, ys : numpy.ndarray
        (T, 16) scaled truth and measurements (NaN where missing or unmeasured).
    us : numpy.ndarray
        (T, m) scaled inputs (with delayed copies when asked for).
    r_diag : numpy.ndarray
        (q,) known sensor noise variances of the measured states, scaled.
    input_mean, input_std : numpy.ndarray
        (2,) physical statistics of the inputs over the segment.
    """

    sample: str
    ds: xr.Dataset
    seg: np.ndarray
    scaler: Scaler
    xs: np.ndarray
    ys: np.ndarray
    us: np.ndarray
    r_diag: np.ndarray
    input_mean: np.ndarray
    input_std: np.ndarray

    @property
    def mean(self) -> np.ndarray:
        """(16,) state scaler mean."""
        return self.scaler.mean

    @property
    def std(self) -> np.ndarray:
        """(16,) state scaler standard deviation."""
        return self.scaler.std


def prepare(
    sample: str,
    source=None,
    sensors: SensorModel | None = None,
    *,
    history_s: float,
    segment_s: float = 40.0,
    input_lags: tuple[int, ...] = (0,),
    record: xr.Dataset | None = None,
) -> Prepared:
    """Load, trim and scale one sample.

    Parameters
    ----------
    sample : str
        Sample id.
    source : BuiltinSource or OpenFASTSource, optional
        Data source (default: built-in).
    sensors : SensorModel, optional
        Sensor model.
    history_s : float
        Seconds of record kept before the segment.
    segment_s : float
        Length of the analysis segment from its start, s (at most the sample's).
    input_lags : tuple of int
        Input delays used as regressors (0 first).
    record : xarray.Dataset, optional
        The full record with measurements, if the caller already loaded it.

    Returns
    -------
    Prepared
    """
    sensors = sensors or SensorModel()
    full = record
    if full is None:
        full = load_sample(sample, source=source, sensors=sensors, span="record")
    ds = _stretch(full, history_s, segment_s)
    check_frozen(ds)  # stuck sensors over exactly the stretch used (segment + history)
    seg = ds["in_segment"].values.astype(bool)
    x, y, u = state_matrix(ds, "truth"), state_matrix(ds, "measurement"), input_matrix(ds)
    measured = np.array([s in sensors.measured for s in STATES])
    scaler = _state_scaler(sample, x[seg], y[seg], measured)
    um, ustd = u[seg].mean(axis=0), u[seg].std(axis=0)
    us = scale_inputs(u, um, ustd)
    noise = np.array([ds[f"{s}_meas"].attrs["noise_std"] for s in sensors.measured])
    return Prepared(
        sample=sample,
        ds=ds,
        seg=seg,
        scaler=scaler,
        xs=scaler.transform(x),
        ys=scaler.transform(y),
        us=lagged(us, input_lags),
        r_diag=(noise / scaler.std[measured]) ** 2,
        input_mean=np.array([ds[v].values[seg].mean() for v in INPUTS]),
        input_std=np.array([ds[v].values[seg].std() for v in INPUTS]),
    )


def scale_inputs(u: np.ndarray, mean: np.ndarray, std: np.ndarray) -> np.ndarray:
    """Inputs z-scored by the segment's statistics (a constant input only centred).

    Parameters
    ----------
    u : numpy.ndarray
        (T, m) physical inputs.
    mean, std : numpy.ndarray
        (m,) their segment mean and standard deviation.

    Returns
    -------
    numpy.ndarray
    """
    return (u - mean) / np.where(std > 1e-12 * np.maximum(1.0, np.abs(mean)), std, 1.0)


def full_noise(r_diag: np.ndarray, measured: np.ndarray, fill: float = 0.0) -> np.ndarray:
    """(16,) scaled sensor-noise variance per state: ``r_diag`` where measured, ``fill`` elsewhere.

    Parameters
    ----------
    r_diag : numpy.ndarray
        (q,) noise variances of the measured states (``Prepared.r_diag``).
    measured : numpy.ndarray
        (16,) bool.
    fill : float
        Value for the unmeasured states.

    Returns
    -------
    numpy.ndarray
    """
    out = np.full(len(STATES), float(fill))
    out[np.asarray(measured, bool)] = r_diag
    return out


def _stretch(full: xr.Dataset, history_s: float, segment_s: float) -> xr.Dataset:
    """The history + (possibly shortened) segment of a record, as an independent copy."""
    seg = full["in_segment"].values.astype(bool)
    i0 = int(np.argmax(seg))
    n_seg = int(round(segment_s / DT))
    if n_seg > int(seg.sum()):
        raise ConfigError(
            f"the analysis segment ({segment_s:g} s) is longer than the sample's window "
            f"({seg.sum() * DT:g} s); shorten case.segment_s or name a longer window."
        )
    i1 = i0 + n_seg
    ds = full.isel(time=slice(max(0, i0 - int(round(history_s / DT))), i1)).copy(deep=True)
    ds["in_segment"].values[:] = False
    ds["in_segment"].values[ds.sizes["time"] - n_seg :] = True
    if n_seg < int(seg.sum()):  # a shortened analysis segment (quick looks, smoke tests)
        ds.attrs["segment_end_s"] = float(full["time"].values[i1 - 1] + DT)
    return ds


def _state_scaler(sample: str, x_seg, y_seg, measured: np.ndarray) -> Scaler:
    """Measured states by their noisy measurements, unmeasured ones by their truth."""
    truth = Scaler.fit(x_seg, STATES) if not measured.all() else None
    try:
        meas = Scaler.fit(
            y_seg[:, measured], [s for s, m in zip(STATES, measured, strict=True) if m]
        )
    except DataError as err:
        raise DataError(f"{sample}: {err}") from None
    mean = truth.mean.copy() if truth is not None else np.zeros(len(STATES))
    std = truth.std.copy() if truth is not None else np.ones(len(STATES))
    mean[measured], std[measured] = meas.mean, meas.std
    return Scaler(mean, std)


def lagged(u: np.ndarray, lags: tuple[int, ...]) -> np.ndarray:
    """Inputs with delayed copies [u_k, u_(k-d1), ...] (the first rows repeat u_0).

    Parameters
    ----------
    u : numpy.ndarray
        (T, m) inputs.
    lags : tuple of int
        Delays in steps, 0 first.

    Returns
    -------
    numpy.ndarray
        (T, m len(lags)) the inputs and their delayed copies.
    """
    if len(lags) == 1:
        return u
    return np.hstack([np.vstack([np.repeat(u[:1], d, axis=0), u[: u.shape[0] - d]]) for d in lags])


def embed(z: np.ndarray, d: int) -> np.ndarray:
    """Delay embedding of a (T, n) series: rows [z_k, z_(k-1), ..., z_(k-d+1)] (first row padded).

    The padded rows (k < d - 1) are never used: windows and filters start at L + d - 1.

    Parameters
    ----------
    z : numpy.ndarray
        (T, n) series.
    d : int
        Embedding depth.

    Returns
    -------
    numpy.ndarray
        (T, n d) embedded series.
    """
    if d == 1:
        return z
    blocks = [z] + [np.vstack([np.repeat(z[:1], j, axis=0), z[:-j]]) for j in range(1, d)]
    return np.hstack(blocks)


def fill_gaps(y: np.ndarray) -> np.ndarray:
    """Linear interpolation of NaN runs per channel (identification data only).

    Parameters
    ----------
    y : numpy.ndarray
        (T, n) measurements with NaN gaps.

    Returns
    -------
    numpy.ndarray
        The gaps filled.
    """
    out = y.copy()
    t = np.arange(y.shape[0])
    for j in range(y.shape[1]):
        bad = ~np.isfinite(out[:, j])
        if bad.all():
            raise DataError(f"channel {STATES[j]!r} has no measurements to identify from.")
        if bad.any():
            out[bad, j] = np.interp(t[bad], t[~bad], out[~bad, j])
    return out
