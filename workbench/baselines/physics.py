"""The physics-model Kalman filter: the built-in simulator's own linearisation as the estimator.

A steady-state KF (:mod:`workbench.filters.steady`) on the closed-loop linearisation of the
built-in simulator (:mod:`workbench.data.simulate.linear`) at the sample's operating point,
driven by the wave excitation and the rotor-effective wind computed from the record's wave
elevation ``Wave1Elev`` and hub wind ``Wind1VelX``, with random-walk biases on the measured
outputs. Two variants:

* ``causal=True`` (the baseline, ``physics_kf``): every input at step k uses the record up to
  step k (causal Wiener filters, :mod:`workbench.baselines.inputs`); everything the filter is
  designed from — the linearisation's operating wind, the equivalent drag, the input and
  output scales, the filters' spectra — comes from the warm-up before the segment.
* ``causal=False`` (the oracle, ``physics_oracle``): the inputs by FFT over the whole record
  (a perfect wave preview) and the operating wind averaged over warm-up + segment — the
  earlier baseline; with :meth:`PhysicsSettings.exact` it is reproduced bit for bit.

Quasi-static operating point (both): the outputs' equilibrium follows a trailing 30 s mean of
the rotor-effective wind through the static map of the simulator (interpolated), the linear
dynamics are those at one operating wind (quasi-LPV), so ramps and slow wind changes do not
appear as large constant errors of the slow channels.

Cost: the closed-loop linearisation (~0.2 s of CPU) is cached per operating point (wind rounded
to ``wind_step``, current) in a :class:`PhysicsBaseline`, the sample's drag is added exactly
(:func:`~workbench.data.simulate.linear.with_drag`), and the ~114-state Riccati equation is
solved by doubling. Docs: docs/physics_baseline.md.

This module is the baseline's public face (:class:`PhysicsBaseline`, :func:`physics_estimates`);
its settings and result types are in :mod:`workbench.baselines.physics_settings`, what it takes
from a record in :mod:`workbench.baselines.physics_record`, the steady-state KF of one run in
:mod:`workbench.baselines.physics_kf`.
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from workbench.baselines.inputs import RotorWindFilter, causal_inputs
from workbench.baselines.physics_kf import PhysicsKalman
from workbench.baselines.physics_record import (
    N_SLOW,
    SLOW_S,
    check_sensors,
    exogenous_inputs,
    segment_steps,
    trailing_mean,
    velocity_std,
    warmup_scale,
)
from workbench.baselines.physics_settings import PhysicsDesign, PhysicsModel, PhysicsSettings
from workbench.data.schema import STATES, state_matrix
from workbench.data.simulate.linear import (
    LinearModel,
    linearize,
    physics_inputs,
    with_drag,
)
from workbench.errors import ConfigError
from workbench.models.source import FixedModel

__all__ = [
    "SLOW_S",
    "PhysicsBaseline",
    "PhysicsDesign",
    "PhysicsModel",
    "PhysicsSettings",
    "physics_estimates",
]

if TYPE_CHECKING:
    from workbench.data.simulate import SimulatorParams

_STATIC_SIZE = 4096  # static equilibria kept (the causal variant's nodes repeat across samples)


class PhysicsBaseline:
    """The physics-model KF for one simulator parameter set, with its caches.

    The caches (closed-loop linearisations per rounded operating wind and current, static
    equilibria per wind node) are owned by the instance: hold one per process or job and
    drop it with the job. Each estimate is a deterministic function of its arguments and the
    settings, cached or not.

    Parameters
    ----------
    params : SimulatorParams, optional
        The simulator's parameters (default: the IEA-15-240-RWT-UMaineSemi deck's).
    settings : PhysicsSettings, optional
        Filter and approximation settings.
    cache_size : int
        Linearisations kept (least recently used dropped first).

    Examples
    --------
    >>> from workbench.data import STATES, load_sample, state_matrix
    >>> rec = load_sample("S5", span="record")
    >>> y = state_matrix(rec, "measurement")[rec["in_segment"].values == 1]
    >>> base = PhysicsBaseline()
    >>> est = base.estimates(rec, mean=y.mean(0), std=y.std(0), measured=STATES, tp=10.0)
    >>> est.shape
    (1600, 16)
    """

    def __init__(
        self,
        params: SimulatorParams | None = None,
        settings: PhysicsSettings | None = None,
        cache_size: int = 32,
    ):
        from workbench.data.simulate import SimulatorParams
        from workbench.data.sources import simulator_model

        if not (isinstance(cache_size, int) and cache_size >= 1):
            raise ConfigError(f"cache_size must be a positive integer, got {cache_size!r}.")
        self.params = params if params is not None else SimulatorParams()
        self.settings = settings if settings is not None else PhysicsSettings()
        self.model = simulator_model(self.params)
        self.cache_size = cache_size
        self._linear: OrderedDict[tuple, LinearModel] = OrderedDict()
        self._static: dict[tuple, np.ndarray] = {}
        self._wind: dict[float, RotorWindFilter] = {}
        self.hits = 0
        self.misses = 0

    def linear_model(self, wind: float, current: float, velocity_std: np.ndarray) -> LinearModel:
        """The closed-loop linearisation at an operating wind, with the sample's drag.

        Parameters
        ----------
        wind : float
            Rotor-effective operating wind, m/s (rounded to ``wind_step`` when set).
        current : float
            Current speed, m/s.
        velocity_std : numpy.ndarray
            (6,) platform velocity standard deviations (equivalent drag), m/s and rad/s.

        Returns
        -------
        LinearModel
        """
        step = self.settings.wind_step
        if step is None:
            return linearize(self.model, wind, current=current, velocity_std=velocity_std)
        return with_drag(self._base(round(wind / step) * step, current), self.model, velocity_std)

    def _base(self, wind: float, current: float) -> LinearModel:
        key = (round(wind, 9), round(float(current), 9))
        if key in self._linear:
            self.hits += 1
            self._linear.move_to_end(key)
            return self._linear[key]
        self.misses += 1
        lm = linearize(self.model, key[0], current=key[1])
        self._linear[key] = lm
        if len(self._linear) > self.cache_size:
            self._linear.popitem(last=False)
        return lm

    def wind_filter(self, mean: float) -> RotorWindFilter:
        """The rotor-averaging filter for a mean hub wind (designed at the mean rounded to 0.1).

        Parameters
        ----------
        mean : float
            Mean hub wind over the design window, m/s.

        Returns
        -------
        RotorWindFilter
        """
        key = round(max(float(mean), 1.0), 1)
        if key not in self._wind:
            s = self.settings
            self._wind[key] = RotorWindFilter.design(
                key, self.params.rna.rotor_radius, self.params.hub_height, s.filter_s, s.ridge
            )
        return self._wind[key]

    def static_outputs(self, wind: float, current: float) -> np.ndarray:
        """The 16 outputs (physical units) at the static equilibrium for a steady wind.

        Parameters
        ----------
        wind : float
            Rotor-effective wind, m/s.
        current : float
            Current speed, m/s.

        Returns
        -------
        numpy.ndarray
            (16,): platform position (m, deg), tower-top deflection, rotor speed (rpm), zero
            rates.
        """
        key = (float(wind), float(current))
        if key not in self._static:
            if len(self._static) >= _STATIC_SIZE:
                self._static.pop(next(iter(self._static)))
            st = self.model.steady_state(float(wind), float(current))
            q = st["q"] * np.r_[1, 1, 1, 180 / np.pi, 180 / np.pi, 180 / np.pi, 1]
            self._static[key] = np.concatenate([q, [st["omega"] * 30 / np.pi], np.zeros(8)])
        return self._static[key]

    def estimates(
        self,
        record: xr.Dataset,
        *,
        mean: np.ndarray,
        std: np.ndarray,
        measured: tuple[str, ...],
        noise_std: Mapping[str, float] | None = None,
        current: float = 0.0,
        tp: float | None = None,
        causal: bool = True,
    ) -> np.ndarray:
        """Scaled estimates of the 16 states over the record's analysis segment.

        Parameters
        ----------
        record : xarray.Dataset
            A whole record as :func:`workbench.data.load_sample` returns it with
            ``span="record"`` (``in_segment``, ``<state>_meas`` with attribute ``noise_std``,
            ``Wave1Elev``, ``Wind1VelX``).
        mean, std : numpy.ndarray
            (16,) scaler of the estimates (physical = scaled * std + mean).
        measured : tuple of str
            The measured states (they get the bias states and the measurement updates).
        noise_std : mapping, optional
            Sensor noise std per measured state, physical units (default: the ``noise_std``
            attribute of each ``<state>_meas``).
        current : float
            Current speed, m/s.
        tp : float or None
            Peak wave period, s: the velocity scale of a displacement whose rate is not
            measured (None: still water).
        causal : bool
            The causal baseline (default) or the oracle (module docstring).

        Returns
        -------
        numpy.ndarray
            (T_seg, 16) scaled estimates.
        """
        return self.run(
            record,
            mean=mean,
            std=std,
            measured=measured,
            noise_std=noise_std,
            current=current,
            tp=tp,
            causal=causal,
        )[0]

    def run(
        self,
        record: xr.Dataset,
        *,
        mean: np.ndarray,
        std: np.ndarray,
        measured: tuple[str, ...],
        noise_std: Mapping[str, float] | None = None,
        current: float = 0.0,
        tp: float | None = None,
        causal: bool = True,
    ) -> tuple[np.ndarray, PhysicsDesign]:
        """:meth:`estimates` and the :class:`PhysicsDesign` it was built from.

        Parameters
        ----------
        record, mean, std, measured, noise_std, current, tp, causal
            As :meth:`estimates`.

        Returns
        -------
        (numpy.ndarray, PhysicsDesign)
        """
        su = self._setup(record, std, measured, noise_std, current, tp, causal)
        kstart, k0, k1 = su["steps"]
        est = su["kf"].filter(su["meas"], su["w"], su["y_eq"], mean, su["steps"])
        if su["scale"] is not std:  # the causal variant's own scale -> the caller's
            est *= su["scale"] / std
        lm, seg = su["lm"], su["seg"]
        return est[seg], PhysicsDesign(causal, lm.wind, lm.order, kstart, k0, k1, *su["filters"])

    def physics_model(
        self,
        record: xr.Dataset,
        *,
        mean: np.ndarray,
        std: np.ndarray,
        measured: tuple[str, ...],
        noise_std: Mapping[str, float] | None = None,
        current: float = 0.0,
        tp: float | None = None,
        causal: bool = True,
    ) -> PhysicsModel:
        """The physics model of a record as a model source for any filter of the workbench.

        The steady-state KF of :meth:`estimates` is one filter on this model; the adaptive
        filters (:func:`workbench.filters.run_filters`, :class:`AdaptiveKalmanFilter`) run
        on it too: y_k = C xi_k + D w_k + v_k with the 14 exogenous inputs w_k.

        Parameters
        ----------
        record, mean, std, measured, noise_std, current, tp, causal
            As :meth:`estimates`.

        Returns
        -------
        PhysicsModel
        """
        su = self._setup(record, std, measured, noise_std, current, tp, causal)
        scale, y_eq, w = su["scale"], su["y_eq"], su["w"]
        m = su["kf"].design(su["meas"], w, y_eq, mean, su["steps"])
        return PhysicsModel(
            source=FixedModel(m["A"], m["B"], h=m["C"], d=m["D"]),
            y=m["y"],
            w=w,
            Q=m["Q"],
            R=m["R"],
            C_all=m["C_all"] * (scale / std)[:, None],
            D_all=m["D_all"] * (scale / std)[:, None],
            y_eq=(y_eq - mean) / std,
            start=su["steps"][0],
            segment=su["seg"],
        )

    def _setup(self, record, std, measured, noise_std, current, tp, causal) -> dict:
        """What a run is built from: steps, inputs, operating point, linear model, KF design."""
        mask, noise = check_sensors(record, measured, noise_std)
        seg, kstart, k0, k1 = segment_steps(record, self.settings.warmup_s)
        force, rotor, extra, filters = self._inputs(record, kstart, k0, causal)
        u_slow = trailing_mean(rotor, N_SLOW)
        u_op = float(u_slow[k0 - 1]) if causal else float(u_slow[kstart:k1].mean())
        meas = state_matrix(record, "measurement")
        scale = warmup_scale(meas[kstart:k0], std, mask) if causal else std
        lm = self.linear_model(u_op, current, velocity_std(record, kstart, k0, tp))
        return {
            "seg": seg,
            "steps": (kstart, k0, k1),
            "filters": filters,
            "meas": meas,
            "scale": scale,
            "lm": lm,
            "y_eq": self._equilibrium(u_slow, kstart, k1, lm, current, causal),
            "w": exogenous_inputs(force, rotor, u_slow),
            "kf": PhysicsKalman(lm, mask, noise, scale, self.settings, extra),
        }

    def _inputs(
        self, record: xr.Dataset, kstart: int, k0: int, causal: bool
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple]:
        """Excitation (T, 6), rotor wind (T,), extra input noise variance (14,), the filters."""
        wave, wind = record["Wave1Elev"].values, record["Wind1VelX"].values
        if not causal:
            force, rotor = physics_inputs(self.model, wave, wind)
            return force, rotor, np.zeros(14), (None, None)
        past = wind[kstart:k0]
        rf = self.wind_filter(float(np.mean(past)) if past.size else 1.0)
        force, rotor, wf, wind_err = causal_inputs(
            wave,
            wind,
            slice(kstart, k0),
            rf,
            start=max(0, kstart - N_SLOW),
            length_s=self.settings.filter_s,
            ridge=self.settings.ridge,
        )
        extra = np.zeros(14)
        if self.settings.spectral_noise:  # F(k), F(k+1): the same error; U(k), U(k+1) alike
            extra[:12] = np.tile(wf.white_var, 2)
            extra[12:] = wind_err
        return force, rotor, extra, (wf, rf)

    def _equilibrium(
        self,
        u_slow: np.ndarray,
        kstart: int,
        k1: int,
        lm: LinearModel,
        current: float,
        causal: bool,
    ) -> np.ndarray:
        """(T, 16) static equilibrium along the slow wind plus the linearisation's offsets."""
        lo, hi = u_slow[kstart:k1].min(), u_slow[kstart:k1].max()
        if causal:  # fixed nodes: the value at step k only uses the nodes around u_slow[k]
            step = self.settings.wind_step or 0.1
            grid = np.arange(np.floor(lo / step), np.ceil(hi / step) + 1) * step
        else:
            grid = np.linspace(lo, hi, 9)
        y_static = np.array([self.static_outputs(float(ug), current) for ug in grid])
        y_eq = np.array([np.interp(u_slow, grid, y_static[:, j]) for j in range(len(STATES))]).T
        y_eq += lm.y_op - self.static_outputs(lm.wind, current)  # the linearisation's offsets
        return y_eq


def physics_estimates(
    record: xr.Dataset,
    *,
    mean: np.ndarray,
    std: np.ndarray,
    measured: tuple[str, ...],
    noise_std: Mapping[str, float] | None = None,
    settings: PhysicsSettings | None = None,
    params: SimulatorParams | None = None,
    current: float = 0.0,
    tp: float | None = None,
    causal: bool = True,
) -> np.ndarray:
    """Scaled physics-KF estimates of the 16 states over a record's analysis segment.

    A pure function (a fresh :class:`PhysicsBaseline` per call); for many samples hold one
    :class:`PhysicsBaseline` and call its :meth:`~PhysicsBaseline.estimates`, which reuses
    the linearisations.

    Parameters
    ----------
    record : xarray.Dataset
        The whole record (``load_sample(..., span="record")``).
    mean, std : numpy.ndarray
        (16,) scaler of the estimates.
    measured : tuple of str
        The measured states.
    noise_std : mapping, optional
        Sensor noise std per measured state (default: the records' ``noise_std`` attributes).
    settings : PhysicsSettings, optional
        Settings (default: :class:`PhysicsSettings`).
    params : SimulatorParams, optional
        Simulator parameters of the linearisation (default: the deck's).
    current : float
        Current speed, m/s.
    tp : float or None
        Peak wave period, s (None: still water).
    causal : bool
        The causal baseline (default) or the oracle with whole-record inputs.

    Returns
    -------
    numpy.ndarray
        (T_seg, 16) scaled estimates.
    """
    return PhysicsBaseline(params, settings).estimates(
        record,
        mean=mean,
        std=std,
        measured=measured,
        noise_std=noise_std,
        current=current,
        tp=tp,
        causal=causal,
    )
