"""System identification: DMD with modal analysis, DMDc, delay embedding and windowed DMD.

The numerical core takes numpy arrays (snapshots as columns, shape (n, N), as in the paper and
PyDMD) and small dataclasses, and returns self-describing results. PyDMD is the reference
implementation wherever it has the algorithm; our own code covers its gaps (method.md §2, §4):
the full-state lift of the reduced operators, multi-step prediction from any initial state with
any future input, and a fast exact windowed identification.

Every identification returns a :class:`LinearModel` (x_{k+1} = A x_k + B u_k): a
:class:`DMDcModel` from every input-driven method (:func:`fit_dmdc`, :func:`fit_robust`, one
window of :class:`WindowedModels`), an autonomous :class:`DMDResult` or
:class:`HankelDMDResult` from DMD; :func:`predict` and :func:`residuals` take any of them.
:class:`WindowedDMDc` windows every method of :class:`WindowConfig`.
"""

from workbench.models.dmd import DMDResult, fit_dmd, select_rank
from workbench.models.dmdc import DMDcModel, fit_dmdc
from workbench.models.hankel import HankelDMDResult, fit_hankel_dmd
from workbench.models.linear import LinearModel, predict, residuals
from workbench.models.modal import ModalTable, modal_table
from workbench.models.robust import fit_robust
from workbench.models.windowed import WindowConfig, WindowedDMDc, WindowedModels, identify_stack

__all__ = [
    "DMDResult",
    "DMDcModel",
    "HankelDMDResult",
    "LinearModel",
    "ModalTable",
    "WindowConfig",
    "WindowedDMDc",
    "WindowedModels",
    "fit_dmd",
    "fit_dmdc",
    "fit_hankel_dmd",
    "fit_robust",
    "identify_stack",
    "modal_table",
    "predict",
    "residuals",
    "select_rank",
]
