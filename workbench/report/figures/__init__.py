"""The report's figures: the paper's Figures 5-19 and the studies beyond it, as PNG files.

Every figure is drawn from the stored inputs (:class:`~workbench.report.inputs.Inputs`) by one
small function of ``(inputs, out_dir)`` (:class:`~workbench.report.figures.common.FigureFunction`)
that writes ``out_dir/<name>.png`` and returns a :class:`~workbench.report.document.Figure`, or
raises :class:`~workbench.report.figures.common.Skip` with one sentence naming what to run when
its data is absent. The functions are registered by name with
:func:`~workbench.report.figures.common.figure` in the modules of this package, by theme:

:mod:`~workbench.report.figures.analysis`
    Figs. 5-17, each from one window of the paper analysis (analysis.nc).
:mod:`~workbench.report.figures.ranks`
    Figs. 18-19, the primary filter at several ranks over the paper's window.
:mod:`~workbench.report.figures.sensitivity`
    ``sens_<setting>``: the overall RMSE against each swept setting.
:mod:`~workbench.report.figures.beyond`
    The ablation, consistency, protocols, forecast skill and natural periods.
:mod:`~workbench.report.figures.study`
    The Optuna study, and copies of its own plots.

:func:`make_figures` draws them all in the order of :data:`FIGURES` and collects the skipped
ones. Conventions (physical units, the paper's three channels, the Agg canvas, 110 dpi):
:mod:`~workbench.report.figures.common`.
"""

from __future__ import annotations

from pathlib import Path

from workbench.report.document import Figure

# the theme modules register their figures when imported
from workbench.report.figures import analysis, beyond, ranks, sensitivity, study  # noqa: F401
from workbench.report.figures.common import REGISTRY, FigureFunction, Skip
from workbench.report.figures.study import study_plots
from workbench.report.inputs import Inputs

#: The paper's figures, in the order of the paper.
PAPER_FIGURES = (
    "fig05_wind",
    "fig06_responses",
    "fig07_dmd_dlc1",
    "fig08_fft",
    "fig09_singular_values",
    "fig10_AB",
    "fig11_rom",
    "fig12_forecast_dlc1",
    "fig13_kf",
    "fig14_welch",
    "fig15_dmd_dlc2",
    "fig16_fixed_model",
    "fig17_forecast_dlc2",
    "fig18_ranks",
    "fig19_errors",
)
#: The figures beyond the paper, then the study's, in the report's order.
OTHER_FIGURES = (
    "sens_rank",
    "sens_window",
    "sens_alpha",
    "sens_threshold",
    "ablation",
    "consistency",
    "protocols",
    "forecast_skill",
    "natural_periods",
    "study_history",
    "study_params",
)
#: (name, function) of every figure, in the report's order.
FIGURES: list[tuple[str, FigureFunction]] = [
    (name, REGISTRY[name]) for name in (*PAPER_FIGURES, *OTHER_FIGURES)
]
if len(FIGURES) != len(REGISTRY):  # a figure registered but not placed would never be drawn
    raise ImportError(f"figures without a place in FIGURES: {set(REGISTRY) - set(dict(FIGURES))}")


def make_figures(inputs: Inputs, out_dir: Path) -> tuple[list[Figure], list[tuple[str, str]]]:
    """Draw every figure whose data is present.

    Parameters
    ----------
    inputs : Inputs
        The report inputs.
    out_dir : Path
        Folder of the PNGs (created).

    Returns
    -------
    figures : list of Figure
        The figures drawn, in the order of :data:`FIGURES`, then the study's Optuna PNGs.
    skipped : list of (str, str)
        (figure name, one sentence naming what to run) of those whose input is missing.
    """
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    figures: list[Figure] = []
    skipped: list[tuple[str, str]] = []
    for name, make in FIGURES:
        try:
            figures.append(make(inputs, out_dir))
        except Skip as exc:
            skipped.append((name, str(exc)))
    figures += study_plots(inputs, out_dir)
    return figures, skipped


__all__ = ["FIGURES", "PAPER_FIGURES", "make_figures"]
