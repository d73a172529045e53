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
"""

from __future__ import annotations

from collections import OrderedDict
from collections.abc import Mapping
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import xarray as xr

from workbench.baselines.inputs import ExcitationFilter, RotorWindFilter, causal_inputs
from workbench.data.schema import DT, STATES, state_matrix
from workbench.data.simulate.linear import (
    LinearModel,
    linearize,
    physics_inputs,
    with_drag,
)
from workbench.errors import ConfigError, DataError
from workbench.filters.steady import run_steady_state, steady_state_gain
from workbench.models.source import FixedModel

if TYPE_CHECKING:
    from workbench.data.simulate import SimulatorParams

#: Trailing window of the quasi-static operating wind, s.
SLOW_S = 30.0
_N_SLOW = int(round(SLOW_S / DT))
_DEG = np.pi / 180
_STATIC_SIZE = 4096  # static equilibria kept (the causal variant's nodes repeat across samples)


@dataclass(frozen=True)
class PhysicsSettings:
    """Settings of the physics-model KF.

    Parameters
    ----------
    input_uncertainty : float
        Process noise: this fraction of each input's warm-up standard deviation, mapped
        through B (Q = B diag((u sigma_w)^2) B^T).
    warmup_s : float
        Seconds the filter runs before the analysis segment (and the design window).
    bias_std : float
        Random-walk step std of the output biases (scaled units; 0: no bias states).
    wind_step : float or None
        Grid of the cached linearisations, m/s: the dynamics are linearised at the operating
        wind rounded to it, and the causal variant's static map uses nodes on it (None:
        linearise at each sample's own operating wind, no cache).
    riccati : {"doubling", "qz"}
        Riccati solver (:func:`~workbench.filters.steady.steady_state_gain`).
    filter_s : float
        Length of the causal input filters, s.
    ridge : float
        Relative white-noise floor of the causal filter designs.
    spectral_noise : bool
        Causal variant: add to the process noise of each input the white noise whose level
        matches the peak of the wave filter's error spectrum, and the wind filter's expected
        error variance (docs/physics_baseline.md).
    """

    input_uncertainty: float = 0.1
    warmup_s: float = 300.0
    bias_std: float = 0.005
    wind_step: float | None = 0.1
    riccati: str = "doubling"
    filter_s: float = 30.0
    ridge: float = 1e-3
    spectral_noise: bool = True

    def __post_init__(self) -> None:
        for name in ("input_uncertainty", "bias_std", "ridge"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and v >= 0):
                raise ConfigError(f"{name} must be a non-negative number, got {v!r}.")
        for name in ("warmup_s", "filter_s", "wind_step"):
            v = getattr(self, name)
            if not (v is None and name == "wind_step") and not (
                isinstance(v, int | float) and v > 0
            ):
                raise ConfigError(f"{name} must be a positive number, got {v!r}.")
        if self.riccati not in ("doubling", "qz"):
            raise ConfigError(f"riccati must be 'doubling' or 'qz', got {self.riccati!r}.")

    @classmethod
    def exact(cls, **changes: float | bool) -> PhysicsSettings:
        """Linearised at each sample's own operating wind (no cache), QZ Riccati solver.

        With ``causal=False`` these are the settings of the earlier baseline, reproduced bit
        for bit.

        Parameters
        ----------
        **changes : float or bool
            Other fields (``input_uncertainty``, ``warmup_s``, ...).

        Returns
        -------
        PhysicsSettings
        """
        return cls(wind_step=None, riccati="qz", **changes)


@dataclass(frozen=True)
class PhysicsDesign:
    """What one physics-KF run was built from (diagnostics).

    Attributes
    ----------
    causal : bool
        The variant.
    wind_op : float
        Operating wind of the linear dynamics, m/s.
    order : int
        Order of the linear model (without the bias states).
    start, first, stop : int
        Steps: the filter starts at ``start``, the segment is ``first`` .. ``stop - 1``.
    wave_filter, wind_filter : ExcitationFilter or RotorWindFilter or None
        The causal input filters (None for the oracle).
    """

    causal: bool
    wind_op: float
    order: int
    start: int
    first: int
    stop: int
    wave_filter: ExcitationFilter | None = None
    wind_filter: RotorWindFilter | None = None


@dataclass(frozen=True)
class PhysicsModel:
    """The physics model of one record as a model source (:meth:`PhysicsBaseline.physics_model`).

    xi_{k+1} = A xi_k + B w_k, y_k = C xi_k + D w_k + v_k in scaled deviations from the
    quasi-static equilibrium, with the output-bias random walks appended to the state.

    Attributes
    ----------
    source : FixedModel
        A, B, H = C (measured rows) and D, for :func:`workbench.filters.run_filters`.
    y : numpy.ndarray
        (T, q) measurements the filter sees (scaled deviations from the equilibrium).
    w : numpy.ndarray
        (T, 14) exogenous inputs (wave excitation at k and k + 1, rotor wind at k and k + 1).
    Q, R : numpy.ndarray
        Process and measurement noise covariances of the baseline.
    C_all, D_all : numpy.ndarray
        (16, n), (16, 14) the 16 outputs of a state: x = C_all xi + D_all w + y_eq.
    y_eq : numpy.ndarray
        (T, 16) scaled equilibrium outputs.
    start : int
        Step at which the baseline's filter starts (xi = 0).
    segment : numpy.ndarray
        (T,) bool, the analysis segment.
    """

    source: FixedModel
    y: np.ndarray
    w: np.ndarray
    Q: np.ndarray
    R: np.ndarray
    C_all: np.ndarray
    D_all: np.ndarray
    y_eq: np.ndarray
    start: int
    segment: np.ndarray

    def outputs(self, xi: np.ndarray, steps: np.ndarray) -> np.ndarray:
        """The 16 scaled state estimates of model states ``xi`` at ``steps``.

        Parameters
        ----------
        xi : numpy.ndarray
            (K, n) model states.
        steps : numpy.ndarray
            (K,) their steps.

        Returns
        -------
        numpy.ndarray
            (K, 16) scaled estimates.
        """
        return xi @ self.C_all.T + self.w[steps] @ self.D_all.T + self.y_eq[steps]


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
        mask, noise = _sensors(record, measured, noise_std)
        seg, kstart, k0, k1 = _window(record, self.settings.warmup_s)
        force, rotor, extra, filters = self._inputs(record, kstart, k0, causal)
        u_slow = _trailing_mean(rotor, _N_SLOW)
        u_op = float(u_slow[k0 - 1]) if causal else float(u_slow[kstart:k1].mean())
        meas = state_matrix(record, "measurement")
        scale = _warmup_scale(meas[kstart:k0], std, mask) if causal else std
        lm = self.linear_model(u_op, current, _velocity_std(record, kstart, k0, tp))
        return {
            "seg": seg,
            "steps": (kstart, k0, k1),
            "filters": filters,
            "meas": meas,
            "scale": scale,
            "lm": lm,
            "y_eq": self._equilibrium(u_slow, kstart, k1, lm, current, causal),
            "w": _input_matrix(force, rotor, u_slow),
            "kf": _Kalman(lm, mask, noise, scale, self.settings, extra),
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
            start=max(0, kstart - _N_SLOW),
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


def _sensors(
    record: xr.Dataset, measured: tuple[str, ...], noise_std: Mapping[str, float] | None
) -> tuple[np.ndarray, np.ndarray]:
    """Mask of the measured states and their noise std (state order)."""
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


def _window(record: xr.Dataset, warmup_s: float) -> tuple[np.ndarray, int, int, int]:
    """Segment flag and the steps: filter start, first and one-past-last segment step."""
    for name in ("in_segment", "Wave1Elev", "Wind1VelX"):
        if name not in record:
            raise DataError(f"the record has no {name!r} (load it with span='record').")
    seg = record["in_segment"].values.astype(bool)
    if not seg.any():
        raise DataError("the record has no analysis segment (in_segment is all 0).")
    k0 = int(np.argmax(seg))
    k1 = int(np.nonzero(seg)[0][-1]) + 1
    return seg, max(0, k0 - int(round(warmup_s / DT))), k0, k1


def _trailing_mean(x: np.ndarray, n: int) -> np.ndarray:
    """Mean of x over the last n steps (fewer at the start)."""
    csum = np.concatenate([[0.0], np.cumsum(x)])
    idx = np.arange(x.size)
    lo = np.maximum(0, idx - n + 1)
    return (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)


def _warmup_scale(meas: np.ndarray, std: np.ndarray, mask: np.ndarray) -> np.ndarray:
    """Internal output scale of the causal variant: measured channels' warm-up std."""
    scale = std.copy()
    with np.errstate(invalid="ignore"):
        s = np.nanstd(meas[:, mask], axis=0)
    ok = np.isfinite(s) & (s > 0)
    scale[np.nonzero(mask)[0][ok]] = s[ok]
    return scale


def _velocity_std(record: xr.Dataset, kstart: int, k0: int, tp: float | None) -> np.ndarray:
    """(6,) platform velocity std over the warm-up for the equivalent drag (m/s, rad/s).

    Measured rates with the sensor noise removed; for an unmeasured rate, the measured
    displacement's std times the peak wave frequency; 0 when neither is measured.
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


def _input_matrix(force: np.ndarray, rotor: np.ndarray, u_slow: np.ndarray) -> np.ndarray:
    """(T, 14) inputs [F(k), F(k+1), U(k) - U_slow(k), U(k+1) - U_slow(k)] (last row held)."""
    w = np.zeros((rotor.size, 14))
    w[:, :6] = force
    w[:-1, 6:12] = force[1:]
    w[-1, 6:12] = force[-1]
    w[:, 12] = rotor - u_slow
    w[:-1, 13] = rotor[1:] - u_slow[:-1]
    w[-1, 13] = rotor[-1] - u_slow[-1]
    return w


class _Kalman:
    """The steady-state KF of one run: the model with output-bias random walks, Q, R, gain.

    Scaled outputs y_s = (y - mean) / scale: C_s = C / scale, R = diag((sigma_v / scale)^2),
    Q = B diag((u sigma_w)^2 + q_extra) B^T + 1e-12 I; the biases are random walks of step
    ``bias_std`` on the measured outputs (unmeasured ones would be unobservable).
    """

    def __init__(self, lm, mask, noise, scale, settings: PhysicsSettings, extra_var) -> None:
        self.lm, self.mask, self.scale, self.settings = lm, mask, scale, settings
        self.extra_var = extra_var
        self.c_all = lm.C / scale[:, None]
        self.d_all = lm.D / scale[:, None]
        self.off_all = np.zeros(len(STATES))
        self.r = np.diag((noise / scale[mask]) ** 2)

    def _model(self, q: np.ndarray) -> tuple:
        """(A, B, C, C_all, Q) with the bias states appended (when ``bias_std`` > 0)."""
        lm, mask = self.lm, self.mask
        a_m, b_m, c, c_all = lm.A, lm.B, self.c_all[mask], self.c_all
        if self.settings.bias_std > 0:  # biases absorb slow offsets of linearisation and record
            nb, na = int(mask.sum()), lm.A.shape[0]
            a_m = np.block([[lm.A, np.zeros((na, nb))], [np.zeros((nb, na)), np.eye(nb)]])
            b_m = np.vstack([lm.B, np.zeros((nb, lm.B.shape[1]))])
            c = np.hstack([c, np.eye(nb)])
            c_all = np.hstack([c_all, np.eye(len(STATES))[:, mask]])
            bias_q = self.settings.bias_std**2 * np.eye(nb)
            q = np.block([[q, np.zeros((na, nb))], [np.zeros((nb, na)), bias_q]])
        return a_m, b_m, c, c_all, q

    def design(self, meas, w, y_eq, mean, steps) -> dict:
        """The model with biases, Q, R and the scaled measurement deviations of one run.

        Parameters
        ----------
        meas : numpy.ndarray
            (T, 16) measurements, physical units.
        w : numpy.ndarray
            (T, 14) exogenous inputs.
        y_eq : numpy.ndarray
            (T, 16) equilibrium outputs, physical units.
        mean : numpy.ndarray
            (16,) scaler mean.
        steps : tuple of int
            (kstart, k0, k1): filter start, segment start, end.

        Returns
        -------
        dict
            ``A``, ``B``, ``C`` (measured rows), ``C_all``, ``D`` (measured rows), ``D_all``,
            ``Q``, ``R`` and ``y`` (T, q) scaled deviations from the equilibrium.
        """
        lm, mask, std = self.lm, self.mask, self.scale
        kstart, k0, _ = steps
        wstd = w[kstart:k0].std(axis=0)
        q = lm.B @ np.diag((self.settings.input_uncertainty * wstd) ** 2 + self.extra_var) @ lm.B.T
        q += 1e-12 * np.eye(lm.order)
        a_m, b_m, c, c_all, q = self._model(q)
        y = ((meas - mean) / std)[:, mask] - ((y_eq - mean) / std)[:, mask]
        return {
            "A": a_m,
            "B": b_m,
            "C": c,
            "C_all": c_all,
            "D": self.d_all[mask],
            "D_all": self.d_all,
            "Q": q,
            "R": self.r,
            "y": y,
        }

    def filter(
        self,
        meas: np.ndarray,
        w: np.ndarray,
        y_eq: np.ndarray,
        mean: np.ndarray,
        steps: tuple[int, int, int],
    ) -> np.ndarray:
        """(T, 16) scaled estimates (NaN outside the filtered steps)."""
        kstart, _, k1 = steps
        m = self.design(meas, w, y_eq, mean, steps)
        gain = steady_state_gain(m["A"], m["C"], m["Q"], m["R"], method=self.settings.riccati)
        outputs = (m["C_all"], m["D_all"], self.off_all)
        offset = self.off_all[self.mask]
        est = run_steady_state(
            m["A"], m["B"], m["C"], m["D"], offset, gain, m["y"], w, kstart, k1, outputs=outputs
        )
        est += (y_eq - mean) / self.scale
        return est
