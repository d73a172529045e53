"""One estimation experiment: samples -> W-DMD model source -> filters -> scores.

:func:`estimate` (:mod:`.core`) composes the layers below it; :class:`EstimationConfig`
(:mod:`.config`) holds every setting; the scores (:mod:`.scores`), diagnostics
(:mod:`.diagnostics`), physics baseline column (:mod:`.physics`) and the result schema
(:mod:`.schema`) are its parts.
"""

from workbench.baselines.settings import BaselineSettings
from workbench.estimate.config import OPTIMISTIC, PROTOCOLS, EstimationConfig
from workbench.estimate.core import estimate
from workbench.estimate.scores import (
    GROUPS,
    N_DISP,
    diverged_estimates,
    measured_disp,
    ratio_to_measure,
)

__all__ = [
    "BaselineSettings",
    "GROUPS",
    "N_DISP",
    "OPTIMISTIC",
    "PROTOCOLS",
    "EstimationConfig",
    "diverged_estimates",
    "estimate",
    "measured_disp",
    "ratio_to_measure",
]
