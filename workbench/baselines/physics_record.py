"""What the physics-model KF takes from a record: sensors, steps, scales and the input matrix.

Pure functions of the record (no model): the measured states and their noise, the filter's
start and the analysis segment, the trailing mean of the quasi-static operating wind, the
causal variant's warm-up output scale, the platform velocity scale of the equivalent drag, and
the (T, 14) exogenous input matrix of the linear model (:mod:`workbench.baselines.physics`).
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np
import xarray as xr

from workbench.data.schema import DT, STATES
from workbench.errors import ConfigError, DataError

#: Trailing window of the quasi-static operating wind, s.
SLOW_S = 30.0
#: The same window in steps.
N_SLOW = int(round(SLOW_S / DT))
_DEG = np.pi / 180


def check_sensors(
    record: xr.Dataset, measured: tuple[str, ...], noise_std: Mapping[str, float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """Mask of the measured states and their noise std (state order).

    Parameters
    ----------
    record : xarray.Dataset
        The whole record (``<state>_meas`` with attribute ``noise_std``).
    measured : tuple of str
        The measured states.
    noise_std : mapping or None
        Sensor noise std per measured state, physical units (None: the records' attributes).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        (16,) bool mask and the (q,) noise std of the measured states.
    """
    unknown = [s for s in measured if s not in STATES]
    if unknown:
        raise ConfigError(f"unknown measured states {unknown}; expected names of {STATES}.")
    mask = np.array([s in measured for s in STATES])
    if not mask.any():
        raise ConfigError("the physics KF needs at least one measured state.")
    names = [s for s in STATES if s in measured]
    missing = [s for s in names if f"{s}_meas" not in record]
    if missing:
        raise DataError(f"the record has no measurements of {missing}.")
    if noise_std is None:
        noise = [record[f"{s}_meas"].attrs["noise_std"] for s in names]
    else:
        noise = [noise_std[s] for s in names]
    return mask, np.array(noise, dtype=float)


def segment_steps(record: xr.Dataset, warmup_s: float) -> tuple[np.ndarray, int, int, int]:
    """Segment flag and the steps: filter start, first and one-past-last segment step.

    Parameters
    ----------
    record : xarray.Dataset
        The whole record (``in_segment``, ``Wave1Elev``, ``Wind1VelX``).
    warmup_s : float
        Seconds the filter runs before the segment (fewer if the record starts later).

    Returns
    -------
    (numpy.ndarray, int, int, int)
        (T,) bool segment flag, the filter's start, the segment's first step and its end.
    """
    for name in ("in_segment", "Wave1Elev", "Wind1VelX"):
        if name not in record:
            raise DataError(f"the record has no {name!r} (load it with span='record').")
    seg = record["in_segment"].values.astype(bool)
    if not seg.any():
        raise DataError("the record has no analysis segment (in_segment is all 0).")
    k0 = int(np.argmax(seg))
    k1 = int(np.nonzero(seg)[0][-1]) + 1
    return seg, max(0, k0 - int(round(warmup_s / DT))), k0, k1


def trailing_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Mean of x over the last n steps (fewer at the start).

    Parameters
    ----------
    x : numpy.ndarray
        (T,) signal.
    n : int
        Window, steps.

    Returns
    -------
    numpy.ndarray
        (T,) trailing means.
    """
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(x.size)
    lo = np.maximum(0, idx - n + 1)
    return (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)


def warmup_scale(meas: np.ndarray, std: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Internal output scale of the causal variant: measured channels' warm-up std.

    Parameters
    ----------
    meas : numpy.ndarray
        (T_w, 16) measurements over the warm-up.
    std : numpy.ndarray
        (16,) the caller's scale (kept where a channel is unmeasured or constant).
    mask : numpy.ndarray
        (16,) bool, the measured states.

    Returns
    -------
    numpy.ndarray
        (16,) scale.
    """
    scale = std.copy()
    with np.errstate(invalid="ignore"):
        s = np.nanstd(meas[:, mask], axis=0)
    ok = np.isfinite(s) & (s > 0)
    scale[np.nonzero(mask)[0][ok]] = s[ok]
    return scale


def velocity_std(record: xr.Dataset, kstart: int, k0: int, tp: float | None) -> np.ndarray:
    """(6,) platform velocity std over the warm-up for the equivalent drag (m/s, rad/s).

    Measured rates with the sensor noise removed; for an unmeasured rate, the measured
    displacement's std times the peak wave frequency; 0 when neither is measured.

    Parameters
    ----------
    record : xarray.Dataset
        The whole record (``<state>_meas`` with attribute ``noise_std``).
    kstart, k0 : int
        The warm-up: steps ``kstart`` .. ``k0 - 1``.
    tp : float or None
        Peak wave period, s (None: still water).

    Returns
    -------
    numpy.ndarray
        (6,) velocity standard deviations, m/s and rad/s.
    """
    w_peak = 2 * np.pi / tp if tp else 0.0
    vstd = []
    for s in STATES[:6]:
        for name, factor in ((f"{s}_dot", 1.0), (s, w_peak)):
            if f"{name}_meas" in record:
                v = record[f"{name}_meas"].values[kstart:k0]
                nstd = record[f"{name}_meas"].attrs["noise_std"]
                vstd.append(factor * np.sqrt(max(np.nanvar(v) - nstd**2, 0.0)))
                break
        else:
            vstd.append(0.0)
    return np.array(vstd) * np.r_[1, 1, 1, _DEG, _DEG, _DEG]


def exogenous_inputs(force: np.ndarray, rotor: np.ndarray, u_slow: np.ndarray) -> np.ndarray:
    """(T, 14) inputs [F(k), F(k+1), U(k) - U_slow(k), U(k+1) - U_slow(k)] (last row held).

    Parameters
    ----------
    force : numpy.ndarray
        (T, 6) wave excitation.
    rotor : numpy.ndarray
        (T,) rotor-effective wind, m/s.
    u_slow : numpy.ndarray
        (T,) its quasi-static part (:func:`trailing_mean` over :data:`SLOW_S`).

    Returns
    -------
    numpy.ndarray
        (T, 14) exogenous inputs w_k of the linear model.
    """
    w = np.zeros((rotor.size, 14))
    w[:, :6] = force
    w[:-1, 6:12] = force[1:]
    w[-1, 6:12] = force[-1]
    w[:, 12] = rotor - u_slow
    w[:-1, 13] = rotor[1:] - u_slow[:-1]
    w[-1, 13] = rotor[-1] - u_slow[-1]
    return w
