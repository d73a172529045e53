"""Settings of one estimation experiment (:class:`EstimationConfig`, all recorded on the result).

Protocols (what the windows are identified from):

* ``measurement`` (default, causal): the noisy measurements — only what a real digital twin
  has. Dropouts are linearly interpolated for identification only (the interpolation looks
  ahead by the length of the gap; the live estimator holds the last value instead).
* ``estimate``: the filter's own posteriors (bootstrapped online, per run), measurements before
  the filter starts.
* ``truth``: the clean simulation states — the paper's apparent protocol; optimistic, and
  labelled so on every output.
* ``offline``: a digital twin commissioned with full instrumentation and deployed with fewer
  sensors. One fixed (A, B) per sample is identified (the configured method and rank) on the
  clean states of the ``offline_train_s`` seconds of record just before the filtered stretch,
  then the filter runs on the target with the sensor layout given (partial layouts allowed);
  the model is never refreshed. Causal: the training data precede everything filtered.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

from workbench.baselines.settings import BaselineSettings
from workbench.data import DT
from workbench.errors import ConfigError
from workbench.filters import PRESETS, FilterSettings
from workbench.models.source import RefreshPolicy
from workbench.models.windowed import WindowConfig

PROTOCOLS = ("measurement", "estimate", "truth", "offline")
PHYSICS = ("causal", "oracle", "none")
OPTIMISTIC = "optimistic: identified on clean simulation states (the paper's apparent protocol)"


@dataclass(frozen=True)
class EstimationConfig:
    """Complete settings of one experiment (all recorded on the result).

    Parameters
    ----------
    model : WindowConfig
        W-DMD settings (window length, rank, method, refresh policy, ...).
    filters : tuple of FilterSettings
        The filter variants that run, side by side (the comparison set; default: the four
        ablations with paper constants). Each has its estimate and its own prior column
        (``<name>_prior``).
    primary : str
        Name of the variant reported as "Kalman" (one of ``filters``); the RTS smoother and
        the forecast skill are the primary's.
    protocol : {"measurement", "estimate", "truth", "offline"}
        Identification source (module docstring): the one setting of what the windows are
        built from (the W-DMD settings have none of their own).
    offline_train_s : float
        Seconds of clean record before the stretch that the ``offline`` protocol identifies its
        fixed model on.
    smoother : bool
        Add the RTS smoother of the primary filter (``rts``; offline: it uses future
        measurements), on the primary's own models and covariances.
    history_s : float
        Seconds of record before the analysis segment (windows, warm-up, calibration).
    segment_s : float
        Length of the analysis segment from its start, s: the paper's 40 s, or shorter for quick
        looks and smoke tests (metrics then cover only that part; recorded on the result); at
        most the sample's window (longer for window samples such as ``DLC2@1600-1700``).
    horizons_s : tuple of float
        Forecast-skill horizons, s.
    forecast_stride_s : float
        Spacing of forecast start points in the segment, s.
    keep_series : bool or tuple of str
        Keep the truth and estimate time series in the result: True (all samples), False
        (metrics only) or the sample ids whose series are kept (the others' are NaN, which
        costs nothing in a compressed file; a matrix job keeps a few showcase samples).
    q0_noise_correction : bool
        When the windows are built from measurements, subtract the sensor-noise part
        R + A R A^T from the residual covariance that initialises Q (the residual of a noisy
        window is e = w + v_(k+1) - A v_k); eigenvalues floored at 1e-4 of the mean sensor
        noise variance.
    baseline : BaselineSettings
        Which baselines run beside the filters (the physics-model KF, its oracle variant, the
        naive baselines) and their frozen parameters (:mod:`workbench.baselines.settings`).
    q0_scale, r0_scale : float
        Multipliers of the initial process-noise covariance Q0 (the first model's residual
        covariance) and of the filter's R (the known sensor noise); 1 = the defaults. Tuning
        knobs (``python -m workbench.tune``): R != 1 deliberately mis-states the noise.
    diagnostics : bool
        Compute the heave frequency check and the forecast skill (False in tuning trials,
        where only the RMSE counts; the variables are then NaN).
    coordinates : {"full", "reduced"}
        Filter in full coordinates (A = U^ A~ U^T, 16 x 16; default) or in the reduced
        coordinates z = U^T x with H_z = H U^, carried over at each refresh with
        T = U^_k^T U^_(k-1) (method.md §4); estimates are mapped back, x = U^ z.
    """

    model: WindowConfig = field(default_factory=WindowConfig)
    filters: tuple[FilterSettings, ...] = tuple(
        PRESETS[k] for k in ("kf", "stf", "sage_husa", "astkf")
    )
    primary: str = "astkf"
    protocol: str = "measurement"
    smoother: bool = True
    history_s: float = 20.0
    segment_s: float = 40.0
    horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0)
    forecast_stride_s: float = 1.0
    keep_series: bool | tuple[str, ...] = True
    q0_noise_correction: bool = True
    baseline: BaselineSettings = field(default_factory=BaselineSettings)
    offline_train_s: float = 600.0
    coordinates: str = "full"
    q0_scale: float = 1.0
    r0_scale: float = 1.0
    diagnostics: bool = True

    def __post_init__(self) -> None:
        if self.model.delays > 1 and not self.model.fast:
            raise ConfigError(
                "a delay embedding (delays > 1) needs the ls or proctor W-DMD, got "
                f"method={self.model.method!r} with kinematic={self.model.kinematic}."
            )
        for name in ("q0_scale", "r0_scale"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v!r}.")
        if self.coordinates not in ("full", "reduced"):
            raise ConfigError(f"coordinates must be 'full' or 'reduced', got {self.coordinates!r}.")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(
                f"unknown protocol {self.protocol!r}; expected one of {', '.join(PROTOCOLS)}."
            )
        names = [f.name for f in self.filters]
        if len(set(names)) != len(names):
            raise ConfigError(f"filter variant names must be unique, got {names}.")
        if self.primary not in names:
            raise ConfigError(
                f"the primary filter {self.primary!r} is not among the variants {names}."
            )
        if self.protocol == "offline" and not self.offline_train_s > self.model.window * DT:
            raise ConfigError(
                f"offline_train_s must be longer than one window ({self.model.window * DT:g} s), "
                f"got {self.offline_train_s}."
            )
        need = (
            self.model.window * DT
            + max(f.calibration_s for f in self.filters)
            + max(f.horizon_s for f in self.filters)
            + 1.0
        )
        if self.model.refresh == "threshold" and self.history_s < need:
            raise ConfigError(
                f"the threshold policy needs history_s >= {need:.1f} s (window, "
                f"calibration and horizon before the segment), got "
                f"{self.history_s} s."
            )
        if not self.horizons_s or min(self.horizons_s) <= 0:
            raise ConfigError(
                f"horizons_s must be one or more positive forecast horizons (s), got "
                f"{self.horizons_s!r}."
            )
        if not max(self.horizons_s) < self.segment_s:  # at most the sample's window: prepare()
            raise ConfigError(
                f"segment_s must be longer than the longest forecast horizon "
                f"({max(self.horizons_s):g} s), got {self.segment_s}."
            )
        if self.history_s < self.model.window * DT:
            raise ConfigError(
                f"history_s ({self.history_s} s) must cover one window "
                f"({self.model.window * DT:.2f} s)."
            )

    def to_dict(self) -> dict:
        """Plain nested dict (provenance)."""
        return asdict(self)

    @property
    def refresh(self) -> RefreshPolicy:
        """The refresh policy: the window's rule with the primary filter's threshold constants."""
        f = dict((f.name, f) for f in self.filters)[self.primary]
        return RefreshPolicy(
            kind=self.model.refresh,
            every_n=self.model.every_n,
            threshold_k=f.threshold_k,
            horizon_s=f.horizon_s,
            average_s=f.average_s,
            calibration_s=f.calibration_s,
        )
