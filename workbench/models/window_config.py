"""Settings of the windowed identification (W-DMD, method.md §5): :class:`WindowConfig`.

Validated on construction (one :class:`~workbench.errors.ConfigError` naming the bad field);
:mod:`workbench.models.windowed` identifies the windows with them. What the windows are built
from (measurements, the filter's estimates, the clean states) is no setting of the windows: the
experiment's protocol decides it (``EstimationConfig.protocol``, the config's
``protocol.identify_on``: the one place it is set).
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np

from workbench.errors import ConfigError
from workbench.models.dmdc import METHODS

REFRESH = ("every", "every_n", "threshold", "never")


@dataclass(frozen=True)
class WindowConfig:
    """Settings of the windowed identification.

    Parameters
    ----------
    window : int
        Window length L in snapshots (L - 1 snapshot pairs); default 100 (2.5 s at 40 Hz).
    step : int
        Spacing of consecutive windows, snapshots (default 1).
    rank : int
        Model rank r (fixed; default 6, the paper's).
    method : {"ls", "proctor"}
        Estimator (:mod:`workbench.models.dmdc`).
    ridge : float
        Ridge parameter for ``"ls"``.
    p : int, optional
        Truncation of Omega for ``"proctor"`` (default n + m).
    refresh : {"every", "every_n", "threshold", "never"}
        When a new model replaces the one in force (``never``: the model identified on the
        window before the filter starts is kept throughout — a fixed (A, B), the paper's
        §4.1.3 DMDc).
    every_n : int
        Refresh interval for ``"every_n"``, steps.
    const_tol : float
        Relative spread below which an input counts as constant in a window.
    iv_lags : int
        Lagged measurements used as instruments (``method="iv"``).
    tlsq_rank : int, optional
        Total-least-squares truncation (``method="tls"``; default n).
    kinematic : bool
        Impose the position-row kinematics (:mod:`workbench.models.robust`).
    stabilize : float, optional
        Pull eigenvalues of each A outside this radius back onto it.
    delays : int
        Delay embedding depth d (Hankel W-DMD, method.md §3): the model state is
        [x_k; x_(k-1); ...; x_(k-d+1)] (16 d channels) and the filter estimates that embedded
        state (its first 16 components are reported). 1: no embedding (the paper's).
    control : bool
        Identify with the inputs (DMD with control, default); False gives plain DMD,
        x_(k+1) = A x_k: the inputs are withheld from the regression and B is zero.
    input_lags : tuple of int
        Delays (steps) of the inputs used as regressors: u_k, u_(k-d1), ... The wave
        excitation of the hull is not a static function of the elevation at the origin (it
        has frequency-dependent magnitude and phase), so a few delayed elevations let the
        linear model represent it (an FIR input filter). Default (0,): the paper's u_k only.

    Notes
    -----
    :class:`~workbench.models.windowed.WindowedDMDc` identifies every method: ``ls`` and
    ``proctor`` without ``kinematic``/``stabilize`` (``fast``) on the batched fast path, the
    noise-robust methods (``bcls``, ``iv``, ``tls``, kinematic, stabilised) window by window
    with :func:`workbench.models.robust.fit_robust`, typically on long windows refreshed every
    few seconds.
    """

    window: int = 100
    step: int = 1
    rank: int = 6
    method: str = "ls"
    ridge: float = 0.0
    p: int | None = None
    refresh: str = "every"
    every_n: int = 40
    const_tol: float = 1e-9
    iv_lags: int = 2
    tlsq_rank: int | None = None
    kinematic: bool = False
    stabilize: float | None = None
    input_lags: tuple[int, ...] = (0,)
    control: bool = True
    delays: int = 1

    @property
    def fast(self) -> bool:
        """Whether the batched fast path applies (ls/proctor, no kinematic/stabilisation)."""
        return self.method in METHODS and not self.kinematic and self.stabilize is None

    def __post_init__(self) -> None:
        from workbench.models.robust import ROBUST_METHODS

        if self.method not in METHODS + ROBUST_METHODS:
            raise ConfigError(
                f"unknown identification method {self.method!r}; expected one of "
                f"{', '.join(METHODS + ROBUST_METHODS)}."
            )
        if self.stabilize is not None and not (0 < self.stabilize <= 1):
            raise ConfigError(f"stabilize must be in (0, 1], got {self.stabilize!r}.")
        if not self.input_lags or min(self.input_lags) < 0 or self.input_lags[0] != 0:
            raise ConfigError(
                f"input_lags must start with 0 and be non-negative, got {self.input_lags!r}."
            )
        if not isinstance(self.delays, int | np.integer) or self.delays < 1:
            raise ConfigError(f"delays must be an integer >= 1, got {self.delays!r}.")
        if self.iv_lags < 1:
            raise ConfigError(f"iv_lags must be >= 1, got {self.iv_lags!r}.")
        if self.refresh not in REFRESH:
            raise ConfigError(
                f"unknown refresh policy {self.refresh!r}; expected one of {', '.join(REFRESH)}."
            )
        if (
            not isinstance(self.rank, int | np.integer)
            or isinstance(self.rank, bool)
            or self.rank < 1
        ):
            raise ConfigError(f"the W-DMD rank must be an integer >= 1, got {self.rank!r}.")
        if not isinstance(self.window, int | np.integer) or self.window <= self.rank:
            raise ConfigError(
                f"the window length ({self.window!r} snapshots) must be an integer "
                f"larger than the rank ({self.rank})."
            )
        if self.step < 1 or self.every_n < 1:
            raise ConfigError("step and every_n must be positive integers.")
        if not (self.ridge >= 0):
            raise ConfigError(f"ridge must be non-negative, got {self.ridge!r}.")

    def to_dict(self) -> dict:
        """Plain-dict form (provenance)."""
        return asdict(self)
