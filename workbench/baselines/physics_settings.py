"""Settings of the physics-model KF and what a run of it is built from (diagnostics, model).

:class:`PhysicsSettings` configures :class:`~workbench.baselines.physics.PhysicsBaseline`;
:class:`PhysicsDesign` records the operating point and input filters of one run;
:class:`PhysicsModel` is the physics model of one record as a model source for any filter.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.baselines.inputs import ExcitationFilter, RotorWindFilter
from workbench.errors import ConfigError
from workbench.models.source import FixedModel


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
