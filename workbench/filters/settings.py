"""Filter settings: the switches and constants of one filter variant, and the four presets.

``kf``, ``stf``, ``sage_husa`` and ``astkf`` (method.md §6) are presets of one
:class:`FilterSettings`; the batched engine (:mod:`workbench.filters.engine`) and the single-run
reference (:mod:`workbench.filters.kalman`) read the same settings.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, replace

from workbench.errors import ConfigError


@dataclass(frozen=True)
class FilterSettings:
    """Switches and constants of one filter variant (method.md §6, §7).

    Parameters
    ----------
    name : str
        Label of the variant in results.
    fading : bool
        Strong-tracking fading factor on.
    rho : float
        Forgetting factor of V_k, in (0, 1].
    beta : float
        Weakening factor, >= 1.
    lambda_max : float
        Cap of the fading factor.
    adapt_q : bool
        Sage–Husa adaptation of Q.
    adapt_r : bool
        Sage–Husa adaptation of R (an ablation; off by default: R is known).
    alpha : float
        Sage–Husa forgetting factor, in (0, 1) (paper: 0.02–0.1).
    weight : {"constant", "classical"}
        Constant alpha (paper) or the classical d_k weight.
    q_form : {"paper", "consistent"}
        Which prior covariance enters the Q update.
    psd_estimators : bool
        Use the PSD-by-construction estimators Q^ = K g g^T K^T (Mohamed & Schwarz 1999) and
        R^ = e e^T + H P H^T with the post-fit residual e (Akhlaghi et al. 2017).
    eps : float
        Relative eigenvalue floor of the PSD projection.
    noise_scales : bool
        Recursive maximum likelihood of two noise scales, Q_k = s_q Q_0 and R_k = s_r R_0
        (the ``adaptive`` preset; :mod:`workbench.filters.scales`). Excludes ``fading``,
        ``adapt_q`` and ``adapt_r``.
    scale_r : bool
        Estimate s_r as well (else R stays R_0 and only s_q moves).
    scale_alpha : float
        Step weight of the recursive scoring, in (0, 1) (memory 1/alpha steps).
    scale_min, scale_max : float
        Bounds of s_q and s_r.
    scale_prior : float
        Standard deviation of the Gaussian prior on log s_q and log s_r around 0 (penalised
        likelihood; ``inf``: plain maximum likelihood).
    threshold_k : float
        Threshold = mean + k std of the calibration forecast errors.
    horizon_s, average_s, calibration_s : float
        Forecast horizon, trailing average and calibration length of the threshold rule, s.
    """

    name: str = "astkf"
    fading: bool = True
    rho: float = 0.95
    beta: float = 1.0
    lambda_max: float = 10.0
    adapt_q: bool = True
    adapt_r: bool = False
    alpha: float = 0.05
    weight: str = "constant"
    q_form: str = "paper"
    psd_estimators: bool = False
    eps: float = 1e-6
    noise_scales: bool = False
    scale_r: bool = True
    scale_alpha: float = 0.0025
    scale_min: float = 1.0
    scale_max: float = 50.0
    scale_prior: float = 0.3
    threshold_k: float = 3.0
    horizon_s: float = 1.0
    average_s: float = 2.0
    calibration_s: float = 10.0

    def __post_init__(self) -> None:
        if not (0 < self.alpha < 1):
            raise ConfigError(f"alpha must be in (0, 1), got {self.alpha!r}.")
        if not (0 < self.rho <= 1):
            raise ConfigError(f"rho must be in (0, 1], got {self.rho!r}.")
        if not (self.beta >= 1):
            raise ConfigError(f"beta must be >= 1, got {self.beta!r}.")
        if not (self.lambda_max >= 1):
            raise ConfigError(f"lambda_max must be >= 1, got {self.lambda_max!r}.")
        if self.weight not in ("constant", "classical"):
            raise ConfigError(f"weight must be 'constant' or 'classical', got {self.weight!r}.")
        if self.q_form not in ("paper", "consistent"):
            raise ConfigError(f"q_form must be 'paper' or 'consistent', got {self.q_form!r}.")
        if self.noise_scales and (self.fading or self.adapt_q or self.adapt_r):
            raise ConfigError(
                "noise_scales (the adaptive filter) replaces the fading factor and the "
                "Sage-Husa adaptation: set fading, adapt_q and adapt_r to false."
            )
        if not (0 < self.scale_alpha < 1 and 0 < self.scale_min <= 1 <= self.scale_max):
            raise ConfigError(
                "scale_alpha must be in (0, 1) and scale_min <= 1 <= scale_max (positive)."
            )
        if not (self.scale_prior > 0):
            raise ConfigError(f"scale_prior must be positive, got {self.scale_prior!r}.")
        if not (self.eps > 0):
            raise ConfigError(f"eps must be positive, got {self.eps!r}.")
        if not (
            self.threshold_k >= 0
            and self.horizon_s > 0
            and self.average_s > 0
            and self.calibration_s > 0
        ):
            raise ConfigError(
                "threshold_k must be >= 0 and horizon_s, average_s, calibration_s positive."
            )

    def to_dict(self) -> dict:
        """Plain-dict form (provenance)."""
        return asdict(self)


#: The four ablations of the paper's filter and the covariance-matching ``adaptive`` filter as
#: presets of one implementation.
PRESETS: dict[str, FilterSettings] = {
    "kf": FilterSettings(name="kf", fading=False, adapt_q=False),
    "stf": FilterSettings(name="stf", fading=True, adapt_q=False),
    "sage_husa": FilterSettings(name="sage_husa", fading=False, adapt_q=True),
    "astkf": FilterSettings(name="astkf", fading=True, adapt_q=True),
    "adaptive": FilterSettings(name="adaptive", fading=False, adapt_q=False, noise_scales=True),
}


def preset(name: str, **overrides) -> FilterSettings:
    """A named preset (``kf``, ``stf``, ``sage_husa``, ``astkf``, ``adaptive``) with overrides.

    Parameters
    ----------
    name : str
        Preset name.
    **overrides
        Fields to change.

    Returns
    -------
    FilterSettings
    """
    if name not in PRESETS:
        raise ConfigError(f"unknown filter {name!r}; expected one of {', '.join(PRESETS)}.")
    return replace(PRESETS[name], **overrides)
