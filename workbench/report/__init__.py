"""Automatic report: the paper's tables, claims and figures regenerated from stored results.

``python -m workbench.report RESULTS... --out reports/NAME`` reads stored netCDF results (a
sweep directory with ``results.nc`` and ``analysis.nc``, an Optuna ``trials.nc``), never
simulates or estimates, and writes ``index.md``, a self-contained ``index.html`` and
``figures/*.png``. Modules: :mod:`~workbench.report.inputs` (reading and classifying),
:mod:`~workbench.report.select` (settings out of a sweep), :mod:`~workbench.report.tables`,
:mod:`~workbench.report.figures`, :mod:`~workbench.report.contents` (the sections in order),
:mod:`~workbench.report.document` (Markdown/HTML) and :mod:`~workbench.report.build`.
"""

from workbench.report.build import build_report

__all__ = ["build_report"]
