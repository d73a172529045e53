"""The report's tables: the paper's Tables 1-4 and claims C1-C11 beside ours, and more.

Beyond the paper: ablation, sensitivities, protocols, natural periods, study, provenance.

Every function takes the stored datasets (:class:`~workbench.report.inputs.Inputs`) and returns
a :class:`~workbench.report.document.Table`; nothing is simulated or estimated. A needed
variable that is absent raises :class:`~workbench.errors.DataError` naming it (the CLI's one
sentence and exit code 2). The paper's numbers come from :func:`workbench.reference.paper`.

Modules: :mod:`~workbench.report.tables.paper` (Tables 1-4),
:mod:`~workbench.report.tables.claims` (the claims C1-C11),
:mod:`~workbench.report.tables.settings` (ablation, filter diagnosis, uncertainty,
sensitivity, protocols, natural periods), :mod:`~workbench.report.tables.study` (the Optuna
study), :mod:`~workbench.report.tables.provenance` (inputs, runs, configurations) and
:mod:`~workbench.report.tables.common` (what they share).
"""

from workbench.report.tables.claims import claims, turning_point_errors
from workbench.report.tables.common import PRETTY
from workbench.report.tables.paper import get_case_row, table1, table2, table3, table4
from workbench.report.tables.provenance import configurations, provenance
from workbench.report.tables.settings import (
    ablation,
    filter_diagnosis,
    natural_periods,
    protocols,
    sensitivity_table,
    uncertainty,
)
from workbench.report.tables.study import study_tables

__all__ = [
    "PRETTY",
    "ablation",
    "claims",
    "configurations",
    "filter_diagnosis",
    "get_case_row",
    "natural_periods",
    "protocols",
    "provenance",
    "sensitivity_table",
    "study_tables",
    "table1",
    "table2",
    "table3",
    "table4",
    "turning_point_errors",
    "uncertainty",
]
