"""Naive baselines that know nothing about the turbine: what a data-driven model must beat.

Three estimators of the states from their own noisy measurements, each run causally from the
first step of the prepared stretch (the history before the segment is their warm-up):

* ``kinematic_kf`` — a constant-velocity Kalman filter per degree of freedom: the state
  [d, d'] of each of the 8 displacement-like channels and its rate, x_{k+1} = F x_k + w_k with
  F = [[1, dt], [0, 1]] and the discrete white-noise acceleration model (Bar-Shalom, Li &
  Kirubarajan 2001, sec. 6.3.2): w_k = [dt^2/2, dt] a_k, var(a_k) = q sigma_v^2 / dt, so that
  the rate's random walk has variance q sigma_v^2 per second whatever the channel (sigma_v: the
  rate's scale of the sample, the same normalisation the RMSE tables use). R is the known
  sensor noise. An unmeasured displacement or rate is estimated from the other (no update);
  a degree of freedom with neither measured is NaN.
* ``random_walk_kf`` — a scalar Kalman filter per channel, x_{k+1} = x_k + w_k with var(w_k) =
  q sigma^2 dt: exponential smoothing with the optimal steady gain; unmeasured channels NaN.
* ``lowpass`` — a causal second-order Butterworth low-pass of each measured channel (bilinear
  transform, cut-off ``fc`` Hz), started at rest on the first measurement; a missing sample
  holds the last input.

One ``q`` (and one cut-off) serves every channel and sample: it is chosen once on DLC1-DLC4
and frozen in ``conf/config.yaml`` (``baseline.kinematic_q``, ...; ``tools/
calibrate_baselines.py`` prints the grid it was chosen from). Nothing here adapts online.

All functions work on scaled arrays (the convention of :class:`~workbench.data.Scaler`):
x~ = (x - mu) / sigma per channel; the kinematic coupling d_{k+1} = d_k + dt d'_k becomes
d~_{k+1} = d~_k + c v~_k + dt mu_v / sigma_d with c = dt sigma_v / sigma_d.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.errors import ConfigError

#: Baseline column names, in result order.
NAIVE = ("kinematic_kf", "random_walk_kf", "lowpass")


@dataclass(frozen=True)
class NaiveSettings:
    """Frozen parameters of the naive baselines.

    Attributes
    ----------
    kinematic_q : float
        Rate random-walk intensity of the kinematic KF, in sigma_v^2 per second.
    random_walk_q : float
        Random-walk intensity of the random-walk KF, in sigma^2 per second.
    lowpass_hz : float
        Cut-off of the Butterworth low-pass, Hz.
    """

    kinematic_q: float = 1.0
    random_walk_q: float = 1.0
    lowpass_hz: float = 1.0

    def __post_init__(self) -> None:
        for name in ("kinematic_q", "random_walk_q", "lowpass_hz"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and np.isfinite(v) and v > 0):
                raise ConfigError(f"baseline.{name} must be a positive number, got {v!r}.")


def kinematic_kf(
    y: np.ndarray, r_diag: np.ndarray, mean: np.ndarray, std: np.ndarray, dt: float, q: float
) -> tuple[np.ndarray, np.ndarray]:
    """Constant-velocity KF of every displacement channel and its rate (module docstring).

    Parameters
    ----------
    y : numpy.ndarray
        (T, 2 n) scaled measurements: n displacements, then their n rates (NaN: not measured).
    r_diag : numpy.ndarray
        (2 n,) scaled noise variances (any value where a channel is never measured).
    mean, std : numpy.ndarray
        (2 n,) the scaler (physical mean and std per channel).
    dt : float
        Step, s.
    q : float
        Rate random-walk intensity, sigma_v^2 per second.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        (T, 2 n) posterior estimates and (T, 2 n) posterior variances, scaled.
    """
    t_len, two_n = y.shape
    n = two_n // 2
    c = dt * std[n:] / std[:n]  # d~ += c v~
    off = dt * mean[n:] / std[:n]
    qs = q * dt * np.stack([[c**2 / 4, c / 2], [c / 2, np.ones(n)]]).transpose(2, 0, 1)
    x = np.zeros((n, 2))
    p = np.zeros((n, 2, 2))
    first = _first_values(y)
    x[:, 0], x[:, 1] = first[:n], first[n:]
    p[:, 0, 0], p[:, 1, 1] = _initial_var(y, r_diag, n), _initial_var(y[:, n:], r_diag[n:], n)
    out = np.empty((t_len, two_n))
    var = np.empty((t_len, two_n))
    r = np.stack([r_diag[:n], r_diag[n:]], axis=1)
    for k in range(t_len):
        if k:
            x = np.stack([x[:, 0] + c * x[:, 1] + off, x[:, 1]], axis=1)
            p = _predict_cv(p, c) + qs
        obs = np.stack([y[k, :n], y[k, n:]], axis=1)
        x, p = _sequential_update(x, p, obs, r)
        out[k, :n], out[k, n:] = x[:, 0], x[:, 1]
        var[k, :n], var[k, n:] = p[:, 0, 0], p[:, 1, 1]
    seen = np.isfinite(y).any(axis=0)
    blind = np.tile(~(seen[:n] | seen[n:]), 2)  # neither the displacement nor its rate
    out[:, blind] = var[:, blind] = np.nan
    return out, var


def _predict_cv(p: np.ndarray, c: np.ndarray) -> np.ndarray:
    """F P F^T for F = [[1, c], [0, 1]], per degree of freedom."""
    p00 = p[:, 0, 0] + 2 * c * p[:, 0, 1] + c**2 * p[:, 1, 1]
    p01 = p[:, 0, 1] + c * p[:, 1, 1]
    return np.stack([np.stack([p00, p01], 1), np.stack([p01, p[:, 1, 1]], 1)], 1)


def _sequential_update(x, p, obs, r) -> tuple[np.ndarray, np.ndarray]:
    """Joint KF update with diagonal R as two scalar updates; NaN components are skipped."""
    for j in (0, 1):
        ok = np.isfinite(obs[:, j])
        s = p[:, j, j] + r[:, j]
        ok &= s > 0  # an exact measurement of an exactly known state: nothing to update
        gain = np.where(ok[:, None], p[:, :, j] / np.where(ok, s, 1.0)[:, None], 0.0)
        x = x + gain * np.where(ok, obs[:, j] - x[:, j], 0.0)[:, None]
        p = p - gain[:, :, None] * p[:, j, None, :]
        p = 0.5 * (p + p.transpose(0, 2, 1))
    return x, p


def random_walk_kf(
    y: np.ndarray, r_diag: np.ndarray, dt: float, q: float
) -> tuple[np.ndarray, np.ndarray]:
    """Scalar random-walk KF per channel (module docstring); NaN where never measured.

    Parameters
    ----------
    y : numpy.ndarray
        (T, q) scaled measurements.
    r_diag : numpy.ndarray
        (q,) scaled noise variances.
    dt : float
        Step, s.
    q : float
        Random-walk intensity, sigma^2 per second.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        (T, q) estimates and variances.
    """
    t_len, nq = y.shape
    x = _first_values(y)
    p = _initial_var(y, r_diag, nq)
    out, var = np.empty((t_len, nq)), np.empty((t_len, nq))
    for k in range(t_len):
        if k:
            p = p + q * dt
        ok = np.isfinite(y[k]) & (p + r_diag > 0)
        gain = np.where(ok, p / np.where(ok, p + r_diag, 1.0), 0.0)
        x = x + gain * np.where(ok, y[k] - x, 0.0)
        p = (1.0 - gain) * p
        out[k], var[k] = x, p
    never = ~np.isfinite(y).any(axis=0)
    out[:, never] = var[:, never] = np.nan
    return out, var


def butterworth2(fc: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Second-order Butterworth low-pass (bilinear transform with pre-warping).

    Parameters
    ----------
    fc : float
        Cut-off, Hz (below the Nyquist frequency).
    dt : float
        Step, s.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        ``b`` (3,) and ``a`` (3,), ``a[0] = 1``: the same as ``scipy.signal.butter(2, fc,
        fs=1/dt)`` (tested).
    """
    if not 0 < fc < 0.5 / dt:
        raise ConfigError(f"the low-pass cut-off must be in (0, {0.5 / dt:g}) Hz, got {fc}.")
    k = np.tan(np.pi * fc * dt)
    norm = 1.0 / (1.0 + np.sqrt(2.0) * k + k * k)
    b0 = k * k * norm
    a = np.array([1.0, 2.0 * (k * k - 1.0) * norm, (1.0 - np.sqrt(2.0) * k + k * k) * norm])
    return np.array([b0, 2 * b0, b0]), a


def lowpass(y: np.ndarray, dt: float, fc: float) -> np.ndarray:
    """Causal Butterworth low-pass of each channel, at rest on its first measurement.

    Parameters
    ----------
    y : numpy.ndarray
        (T, q) scaled measurements (NaN: missing; a channel never measured stays NaN).
    dt : float
        Step, s.
    fc : float
        Cut-off, Hz.

    Returns
    -------
    numpy.ndarray
        (T, q) filtered channels.
    """
    b, a = butterworth2(fc, dt)
    never = ~np.isfinite(y).any(axis=0)
    held = _hold(y)
    out = np.empty_like(held)
    x1 = x2 = held[0]
    y1 = y2 = held[0]  # at rest: the steady state of a constant input (unit DC gain)
    for k in range(held.shape[0]):
        xk = held[k]
        yk = b[0] * xk + b[1] * x1 + b[2] * x2 - a[1] * y1 - a[2] * y2
        out[k] = yk
        x2, x1, y2, y1 = x1, xk, y1, yk
    out[:, never] = np.nan
    return out


def _hold(y: np.ndarray) -> np.ndarray:
    """Missing samples replaced by the last finite one (the first finite one before it)."""
    y = np.array(y, float)
    first = _first_values(y)
    y[0] = np.where(np.isfinite(y[0]), y[0], first)
    for k in range(1, y.shape[0]):
        bad = ~np.isfinite(y[k])
        if bad.any():
            y[k, bad] = y[k - 1, bad]
    return y


def _first_values(y: np.ndarray) -> np.ndarray:
    """The first finite value of each column (0 where there is none)."""
    ok = np.isfinite(y)
    idx = np.argmax(ok, axis=0)
    vals = y[idx, np.arange(y.shape[1])]
    return np.where(ok.any(axis=0), vals, 0.0)


def _initial_var(y: np.ndarray, r_diag: np.ndarray, n: int) -> np.ndarray:
    """P0: the noise variance of a measured channel, one scaled unit otherwise."""
    measured = np.isfinite(y[:, :n]).any(axis=0)
    return np.where(measured, r_diag[:n], 1.0)


def naive_estimates(
    ys: np.ndarray, r_diag: np.ndarray, mean: np.ndarray, std: np.ndarray, dt: float, s
) -> dict[str, np.ndarray]:
    """Every naive baseline of one sample over its prepared stretch.

    Parameters
    ----------
    ys : numpy.ndarray
        (T, 16) scaled measurements (NaN where unmeasured or missing).
    r_diag : numpy.ndarray
        (16,) scaled noise variances (any value where unmeasured).
    mean, std : numpy.ndarray
        (16,) the state scaler.
    dt : float
        Step, s.
    s : NaiveSettings
        Frozen parameters.

    Returns
    -------
    (dict, dict) of numpy.ndarray
        Column name -> (T, 16) scaled estimates, and -> (T, 16) their posterior variances
        (the two Kalman filters only; the low-pass has none).
    """
    kin, kin_var = kinematic_kf(ys, r_diag, mean, std, dt, s.kinematic_q)
    rw, rw_var = random_walk_kf(ys, r_diag, dt, s.random_walk_q)
    est = {"kinematic_kf": kin, "random_walk_kf": rw, "lowpass": lowpass(ys, dt, s.lowpass_hz)}
    return est, {"kinematic_kf": kin_var, "random_walk_kf": rw_var}
