"""Settings of the paper's single-window analyses and the kind of their stored dataset."""

from __future__ import annotations

from dataclasses import dataclass

from workbench.data.schema import STATES
from workbench.errors import ConfigError

#: Attribute that tells a stored analysis from an estimation result.
KIND = "paper_analysis"


@dataclass(frozen=True)
class AnalysisConfig:
    """Windows and settings of the single-window analyses (seconds of the 1800 s records).

    Attributes
    ----------
    regular, stochastic : str
        The DLC of the regular-wave/steady-wind and of the stochastic analyses.
    rank : int
        DMDc rank of the constant (A, B) models (Figs. 10, 11, 16).
    energy : float
        Singular-value energy cut (Fig. 9; C1).
    svd_window, rom_window : tuple of float
        C1's and C5's window (DLC1 1685-1700 s).
    freq_window : tuple of float
        DMD and FFT window of the frequency identification (Figs. 7, 8, 15).
    welch_window : tuple of float
        Welch window (Fig. 14: 200-1800 s).
    welch_nperseg : int
        Samples per Welch segment.
    response_window : tuple of float
        Fig. 6's window.
    forecast_start : float
        First sample of the forecast training windows (Figs. 12, 17).
    forecast_train, forecast_steps : int
        Training snapshots (600) and predicted steps after them (900).
    forecast_rank : int or float, optional
        DMD truncation of the forecasts (integer rank or energy fraction; default ``rank``,
        the paper's 6).
    fixed_start : float
        Start of the fixed-(A, B) identification window (Fig. 16), identified on
        ``forecast_train`` steps and run to ``fixed_end``.
    fixed_end : float
        End of the fixed-(A, B) simulation.
    fixed_split : float
        Time after which the paper reports the fixed model failing (C7: 1640 s).
    kf_seed : int
        Noise seed of the measurements of the constant-model KF (Fig. 13; C6).
    """

    regular: str = "DLC1"
    stochastic: str = "DLC2"
    rank: int = 6
    energy: float = 0.95
    svd_window: tuple[float, float] = (1685.0, 1700.0)
    rom_window: tuple[float, float] = (1685.0, 1700.0)
    freq_window: tuple[float, float] = (1600.0, 1700.0)
    welch_window: tuple[float, float] = (200.0, 1800.0)
    welch_nperseg: int = 16000
    response_window: tuple[float, float] = (1650.0, 1750.0)
    forecast_start: float = 1685.0
    forecast_train: int = 600
    forecast_steps: int = 900
    forecast_rank: float | None = None
    fixed_start: float = 1600.0
    fixed_end: float = 1700.0
    fixed_split: float = 1640.0
    kf_seed: int = 1685

    def __post_init__(self) -> None:
        if not (isinstance(self.rank, int) and 1 <= self.rank <= len(STATES)):
            raise ConfigError(f"analysis rank must be an integer in 1..16, got {self.rank!r}.")
        if not 0 < self.energy < 1:
            raise ConfigError(f"analysis energy must be in (0, 1), got {self.energy!r}.")
        for name in ("svd_window", "rom_window", "freq_window", "welch_window", "response_window"):
            lo, hi = getattr(self, name)
            if not 0 <= lo < hi:
                raise ConfigError(f"analysis {name} must be (start, end) with start < end.")

    @property
    def dlcs(self) -> list[str]:
        """The analysed DLCs: ``[regular, stochastic]`` (the ``dlc`` dimension)."""
        return [self.regular, self.stochastic]
