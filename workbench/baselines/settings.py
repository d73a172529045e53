"""Which baselines run beside the data-driven filters, and their frozen parameters.

:class:`BaselineSettings` is the ``baseline`` block of ``conf/config.yaml``, field for field
(``baseline.physics``, ``baseline.kinematic_q``, ...): the physics-model KF
(:mod:`workbench.baselines.physics`, causal ``physics_kf`` and the oracle ``physics_oracle``)
and the naive baselines without a turbine model (:mod:`workbench.baselines.naive`).
:class:`~workbench.estimate.EstimationConfig` holds one as ``baseline``.
"""

from __future__ import annotations

from dataclasses import dataclass

from workbench.baselines.naive import NaiveSettings
from workbench.baselines.physics_settings import PhysicsSettings
from workbench.data import DT
from workbench.errors import ConfigError

#: The naive baselines' parameters (positive numbers).
NAIVE_KNOBS = ("kinematic_q", "random_walk_q", "lowpass_hz")


@dataclass(frozen=True)
class BaselineSettings:
    """The baselines of an experiment (the ``baseline`` config block).

    Parameters
    ----------
    physics : bool
        Add ``physics_kf``: the causal physics-model KF on the built-in simulator's own
        linearisation at the sample's operating point (:mod:`workbench.baselines.physics`;
        inputs only up to each step), warmed up over ``warmup_s`` before the segment; on
        OpenFAST records the simulator's linearisation meets real data.
    oracle : bool
        Add ``physics_oracle``: the same KF with inputs computed by FFT over the whole record
        (a perfect wave preview: not causal, a bound rather than an estimator).
    input_uncertainty : float
        Process noise of the physics KF: this fraction of each input's standard deviation,
        propagated through B (wave excitation forces and rotor-effective wind).
    warmup_s : float
        Seconds the physics KF runs before the analysis segment.
    bias_std : float
        Per-step random-walk standard deviation (normalized units) of output-bias states that
        absorb slow offsets between the linearisation and the record (0: none).
    naive : bool
        Add the naive baselines ``kinematic_kf``, ``random_walk_kf`` and ``lowpass``
        (:mod:`workbench.baselines.naive`: no turbine model; one frozen parameter each, chosen
        on DLC1-DLC4 of the OpenFAST records by ``tools/calibrate_baselines.py``).
    kinematic_q : float
        Constant-velocity KF: random-walk intensity of the rate, sigma_v^2 per second (the
        RMSE is flat over 0.2-100).
    random_walk_q : float
        Random-walk KF: random-walk intensity of the channel, sigma^2 per second.
    lowpass_hz : float
        Cut-off of the causal second-order Butterworth low-pass, Hz (below the Nyquist
        frequency 1 / (2 dt)).
    """

    physics: bool = True
    oracle: bool = False
    input_uncertainty: float = 0.1
    warmup_s: float = 300.0
    bias_std: float = 0.005
    naive: bool = True
    kinematic_q: float = 1.0
    random_walk_q: float = 0.16
    lowpass_hz: float = 1.25

    def __post_init__(self) -> None:
        for name in NAIVE_KNOBS:
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and v > 0):
                raise ConfigError(f"baseline.{name} must be a positive number, got {v!r}.")
        if self.lowpass_hz >= 0.5 / DT:
            raise ConfigError(
                f"the low-pass cut-off must be below {0.5 / DT:g} Hz, got {self.lowpass_hz}."
            )

    @classmethod
    def none(cls) -> BaselineSettings:
        """No baselines at all (the rank study, the live replay)."""
        return cls(physics=False, oracle=False, naive=False)

    @property
    def naive_settings(self) -> NaiveSettings:
        """The naive baselines' frozen parameters."""
        return NaiveSettings(
            kinematic_q=self.kinematic_q,
            random_walk_q=self.random_walk_q,
            lowpass_hz=self.lowpass_hz,
        )

    def physics_settings(self, causal: bool) -> PhysicsSettings:
        """The physics KF's settings: the causal ``physics_kf`` or the oracle's.

        Parameters
        ----------
        causal : bool
            True for ``physics_kf``; False for ``physics_oracle``, the earlier baseline bit
            for bit (:meth:`PhysicsSettings.exact`).

        Returns
        -------
        PhysicsSettings
        """
        make = PhysicsSettings if causal else PhysicsSettings.exact
        return make(
            input_uncertainty=self.input_uncertainty,
            warmup_s=self.warmup_s,
            bias_std=self.bias_std,
        )
