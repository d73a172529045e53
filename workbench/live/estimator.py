"""The streaming estimator: W-DMD + an adaptive Kalman filter, one sample at a time.

A digital twin receives one measurement y_k and one input u_k every 25 ms.
:class:`Estimator` turns each into the state estimate x^_k and its standard deviation, with
memory that does not grow with the record: the last L snapshots for the window (O(L n)), the
filter state (x^, P, Q, R, V) and, for the threshold policy, h in-flight forecasts. It is the
batch path's computation, step for step (tests: equal to :func:`workbench.estimate.estimate`
to 1e-10 under the measurement protocol):

1. warm-up: the first L samples fill the window (``ready`` is False, estimates are NaN);
2. at sample L - 1 the first model is identified and the filter initialised (method.md §6:
   x^ = y, P0 = R on the measured states (1 elsewhere), Q0 from the first model's residuals
   minus the sensor-noise part, R = the known sensor noise);
3. from sample L on, each step forms the prior with the model of the window ending at k - 1
   (the refresh policy decides whether a new one takes over), updates it with y_k, and
   appends y_k to the window.

Missing components of y_k (NaN) drop out of the update; in the window they hold their last
value (the batch path interpolates them linearly, which looks ahead by the gap's length).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.data.sensors import Scaler
from workbench.errors import ConfigError, DataError
from workbench.filters.astkf import project_psd
from workbench.filters.engine import FilterBank, StepOutput
from workbench.filters.init import residual_q0
from workbench.filters.settings import PRESETS, FilterSettings
from workbench.models.source import ModelStep, RefreshPolicy
from workbench.models.windowed import WindowConfig
from workbench.models.windowed_source import OnlineWindowedSource, fit_window


@dataclass
class StepInfo:
    """What the last :meth:`Estimator.step` did (for live views and logs).

    Attributes
    ----------
    k : int
        Index of the sample (0 for the first).
    refreshed : bool
        A newly identified model took over at this step.
    lam : float
        Fading factor lambda_k (1 for filters without strong tracking).
    nis : float
        Normalised innovation squared over the observed rows.
    n_obs : int
        Observed rows.
    x_prior : numpy.ndarray
        (n,) prior x^-_k, physical units.
    """

    k: int
    refreshed: bool = False
    lam: float = 1.0
    nis: float = float("nan")
    n_obs: int = 0
    x_prior: np.ndarray | None = None


class Estimator:
    """W-DMD + Kalman filter over a stream of samples (a digital twin's estimator).

    Parameters
    ----------
    noise_std : numpy.ndarray
        (q,) standard deviation of each measured channel's sensor noise, physical units
        (the filter's R; method.md §6).
    window : WindowConfig, optional
        W-DMD settings (default: L = 100, rank 6, ``every``: the paper's).
    settings : FilterSettings, optional
        Filter variant (default: the paper's ASTKF).
    measured : numpy.ndarray of bool, optional
        (n,) which states are measured (default: all); y_k then holds the measured ones.
    scaler, input_scaler : Scaler, optional
        z-scoring of states and inputs (method.md §1). Default: fitted on the warm-up window
        (causal), states on their measurements.
    dt : float
        Sampling interval, s.
    refresh : RefreshPolicy, optional
        When a new model takes over (default: ``window.refresh`` with its ``every_n`` and the
        filter settings' threshold constants).
    q0_noise_correction : bool
        Remove the sensor-noise part from Q0 (the window holds noisy measurements).
    calibration_end : int, optional
        Sample index at which the threshold policy's calibration ends (default: L +
        ``calibration_s`` / dt).

    Examples
    --------
    >>> est = Estimator(noise_std=0.5 * y.std(axis=0))            # doctest: +SKIP
    >>> for y_k, u_k in zip(y, u):                                  # doctest: +SKIP
    ...     x_hat, std = est.step(y_k, u_k)
    """

    def __init__(
        self,
        noise_std: np.ndarray,
        window: WindowConfig | None = None,
        settings: FilterSettings | None = None,
        *,
        measured: np.ndarray | None = None,
        scaler: Scaler | None = None,
        input_scaler: Scaler | None = None,
        dt: float = 0.025,
        refresh: RefreshPolicy | None = None,
        q0_noise_correction: bool = True,
        calibration_end: int | None = None,
    ) -> None:
        self.window = window or WindowConfig()
        self.settings = settings or PRESETS["astkf"]
        if self.window.delays != 1 or self.window.input_lags != (0,):
            raise ConfigError("the streaming estimator takes delays=1 and input_lags=(0,).")
        self.noise_std = np.atleast_1d(np.asarray(noise_std, float))
        self.measured = None if measured is None else np.asarray(measured, bool)
        self.scaler, self.input_scaler = scaler, input_scaler
        self.dt, self.q0_noise_correction = float(dt), q0_noise_correction
        self.calibration_end = calibration_end
        s = self.settings
        self.refresh = refresh or RefreshPolicy(
            self.window.refresh,
            self.window.every_n,
            s.threshold_k,
            s.horizon_s,
            s.average_s,
            s.calibration_s,
        )
        self.k = -1
        self.info = StepInfo(k=-1)
        self._warm_y: list[np.ndarray] = []
        self._warm_u: list[np.ndarray] = []
        self._last: tuple | None = None  # (x^_k, model, H, u_k) for the threshold monitor

    @property
    def ready(self) -> bool:
        """Whether the warm-up is over (the estimates are numbers)."""
        return self.k >= self.window.window - 1

    def step(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Take the measurement y_k and the input u_k; return x^_k and its standard deviation.

        Parameters
        ----------
        y : numpy.ndarray
            (q,) measurements at step k, physical units (NaN where missing).
        u : numpy.ndarray
            (m,) inputs at step k (wave elevation, wind speed).

        Returns
        -------
        (numpy.ndarray, numpy.ndarray)
            (n,) posterior x^_k and sqrt(diag P_k), physical units (NaN during the warm-up).
        """
        y, u = np.asarray(y, float).ravel(), np.asarray(u, float).ravel()
        self.k += 1
        if self.k < self.window.window - 1:
            return self._warm(y, u)
        if self.k == self.window.window - 1:
            self._warm(y, u)
            return self._start()
        return self._filter(y, u)

    def _warm(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        self._warm_y.append(y)
        self._warm_u.append(u)
        self.info = StepInfo(k=self.k)
        n = self._n(y.size)
        return np.full(n, np.nan), np.full(n, np.nan)

    def _n(self, q: int) -> int:
        return q if self.measured is None else self.measured.size

    def _start(self) -> tuple[np.ndarray, np.ndarray]:
        """Scale the warm-up, identify the first model, initialise the filter (step 2)."""
        yw, uw = np.array(self._warm_y), np.array(self._warm_u)
        self._warm_y, self._warm_u = [], []
        q, n = yw.shape[1], self._n(yw.shape[1])
        meas = np.ones(n, bool) if self.measured is None else self.measured
        if int(meas.sum()) != q or self.noise_std.size != q:
            raise DataError(
                f"y has {q} channels and noise_std {self.noise_std.size}; expected one per "
                f"measured state ({int(meas.sum())})."
            )
        if not meas.all():
            raise ConfigError("identifying from measurements needs every state measured.")
        if self.scaler is None:
            self.scaler = Scaler.fit(_hold(yw), [f"y[{j}]" for j in range(q)])
        if self.input_scaler is None:
            m, s = uw.mean(axis=0), uw.std(axis=0)
            self.input_scaler = Scaler(m, np.where(s > 1e-12 * np.maximum(1.0, abs(m)), s, 1.0))
        z, v = self.scaler.transform(_hold(yw)), self.input_scaler.transform(uw)
        self._hold = z[-1].copy()
        if not self.window.control:
            v = np.zeros_like(v)
        self._r_diag = (self.noise_std / self.scaler.std) ** 2
        self._u_prev = v[-1]
        big_l = self.window.window
        sc = np.asarray(self.scaler.std, float)  # physical channel scales (kinematic rows)
        self.source = OnlineWindowedSource(
            self.window,
            z[None],
            v[None, :-1],
            start=big_l,
            dt=self.dt,
            r_diag=self._r_diag[None],
            scale=sc[None],
        )
        first = fit_window(z.T, v[:-1].T, self.window, self.dt, r_diag=self._r_diag, scale=sc)
        noise = self._r_diag if self.q0_noise_correction else None
        q0 = project_psd(residual_q0(z.T, v[:-1].T, first.A, first.B, noise)[None], 1e-6)
        x0 = np.nan_to_num(self.scaler.transform(yw[-1]))
        self.bank = FilterBank(
            [self.settings],
            np.eye(n),
            x0[None],
            np.diag(self._r_diag)[None],
            q0[0],
            np.diag(self._r_diag)[None],
        )
        self.tracker = self.refresh.tracker(1, n, big_l, self.dt, self.calibration_end)
        self.info = StepInfo(k=self.k, x_prior=None)
        return self._output()

    def _filter(self, y: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Step 3: observe the threshold monitor, prior, update, append y_k to the window."""
        z = self.scaler.transform(y)
        v = self.input_scaler.transform(u) if self.window.control else np.zeros(u.size)
        if self._last is not None:  # the forecast started at k - 1 meets y_k
            x_prev, model, h, u_prev = self._last
            self.tracker.observe(self.k - 1, x_prev, model, h, u_prev, z[None])
        model = self.source.model(self.k, self.tracker.wants(self.k), self.bank.x)
        out: StepOutput = self.bank.step(model, self._u_prev[None], z[None])
        self._hold = np.where(np.isfinite(z), z, self._hold)
        self.source.push(self._hold[None], self._u_prev[None])
        self._last = (self.bank.x.copy(), model, out.h, v[None])
        self._u_prev = v
        self.info = StepInfo(
            k=self.k,
            refreshed=bool(model.refreshed[0]),
            lam=float(out.lam[0]),
            nis=float(out.nis[0]),
            n_obs=int(out.n_obs[0]),
            x_prior=self.scaler.inverse(out.x_prior[0]),
        )
        self.model: ModelStep = model
        return self._output()

    def _output(self) -> tuple[np.ndarray, np.ndarray]:
        x = self.scaler.inverse(self.bank.x[0])
        std = np.sqrt(np.maximum(np.diagonal(self.bank.P[0]), 0.0)) * self.scaler.std
        return x, std


def _hold(y: np.ndarray) -> np.ndarray:
    """Fill NaN by the last value of the channel (the first value backwards at the start)."""
    out = np.array(y, float)
    for j in range(out.shape[1]):
        ok = np.isfinite(out[:, j])
        if not ok.any():
            raise DataError(f"channel {j} has no measurement in the warm-up window.")
        idx = np.where(ok, np.arange(out.shape[0]), 0)
        np.maximum.accumulate(idx, out=idx)
        first = int(np.argmax(ok))
        idx[:first] = first
        out[:, j] = out[idx, j]
    return out
