"""System identification: DMD with modal analysis, DMDc, delay embedding and windowed DMD.

The numerical core takes numpy arrays (snapshots as columns, shape (n, N), as in the paper and
PyDMD) and small dataclasses, and returns self-describing results. PyDMD is the reference
implementation wherever it has the algorithm; our own code covers its gaps (method.md §2, §4):
the full-state lift of the reduced operators, multi-step prediction from any initial state with
any future input, and a fast exact windowed identification.
"""

from workbench.models.dmd import DMDResult, fit_dmd, select_rank
from workbench.models.dmdc import DMDcModel, fit_dmdc, predict, residuals
from workbench.models.modal import ModalTable, modal_table

__all__ = [
    "DMDResult",
    "DMDcModel",
    "ModalTable",
    "fit_dmd",
    "fit_dmdc",
    "modal_table",
    "predict",
    "residuals",
    "select_rank",
]
