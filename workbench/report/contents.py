"""What the report says: its sections in order, from the tables and figures of the inputs.

:func:`document` draws the figures (:func:`workbench.report.figures.make_figures`), computes the
tables (:mod:`workbench.report.tables`, :mod:`workbench.report.spectral`) and puts both in the
report's sections: the paper reproduced (Tables 1-4, claims C1-C11, Figures 5-19), beyond the
paper, the Optuna study, the provenance, and what was left out with what to run for it.
:mod:`workbench.report.build` writes the result to the report's folder.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench.reference import paper
from workbench.report import figures
from workbench.report import tables as T
from workbench.report.document import Document, Figure, Table
from workbench.report.figures.study import RUN_STUDY
from workbench.report.inputs import PAPER_COMMAND, Inputs, MissingInput
from workbench.report.select import base, describe_base, primary, setting
from workbench.report.spectral import spectral_table


def document(inp: Inputs, out: Path, title, say) -> tuple[Document, list[dict]]:
    """The report's document, its figures drawn to ``out/figures``.

    Parameters
    ----------
    inp : Inputs
        The report inputs.
    out : Path
        The report's folder (the PNGs go to its ``figures`` folder, which exists).
    title : str or None
        The title (None: the default).
    say : callable
        Called with a line on the figures drawn.

    Returns
    -------
    doc : Document
        The sections, tables and figures, in order.
    skipped : list of dict
        ``{"item", "reason"}`` of every table or figure left out, with what to run for it.
    """
    res = inp.results
    src = "" if res is None else str(res.attrs.get("source", ""))
    doc = Document(title or "W-DMD + ASTKF state estimation of a floating wind turbine: report")
    t = time.perf_counter()
    figs, fig_skips = figures.make_figures(inp, out / "figures")
    by_name = {f.name: f for f in figs}
    say(f"{len(figs)} figures drawn in {time.perf_counter() - t:.1f} s")
    skipped = [{"item": n, "reason": r} for n, r in fig_skips]

    doc.p(_intro(inp, src))
    _paper(doc, skipped, inp, by_name)
    _beyond(doc, skipped, inp, by_name)
    _study(doc, skipped, inp, figs)
    _provenance(doc, skipped, inp)
    if skipped:
        doc.h(2, "Not in this report")
        rows = [[s["item"], s["reason"]] for s in skipped]
        what = "Items left out, and what to run for them"
        doc.add(Table("skipped", what, ["item", "reason"], rows))
    return doc, skipped


def _paper(doc: Document, skipped: list, inp: Inputs, by_name: dict[str, Figure]) -> None:
    """Section 1: the paper's Tables 1-4, claims C1-C11 and Figures 5-19."""
    doc.h(2, "1. The paper reproduced")
    doc.p(
        f"Reference: {paper()['citation']}. Every table prints the paper's published numbers "
        "(embedded in workbench/reference/paper.json) beside ours."
    )
    doc.h(3, "Tables 1-4")
    _add(doc, skipped, "Table 1", lambda: T.table1(inp))
    _add(doc, skipped, "Table 2", lambda: T.table2(inp))
    _add(doc, skipped, "Table 3", lambda: T.table3(inp))
    _add(doc, skipped, "Table 4", lambda: T.table4(inp))
    doc.h(3, "Claims C1-C11")
    _add(doc, skipped, "claims", lambda: T.claims(inp))
    doc.h(3, "Figures 5-19")
    for name in figures.PAPER_FIGURES:
        if name in by_name:
            doc.add(by_name[name])


def _beyond(doc: Document, skipped: list, inp: Inputs, by_name: dict[str, Figure]) -> None:
    """Section 2: spectral metrics, sensitivities, ablation, uncertainty, protocols, forecasts."""
    doc.h(2, "2. Beyond the paper")
    _add(doc, skipped, "spectral and fatigue metrics", lambda: spectral_table(inp))
    doc.h(3, "Sensitivity to rank, window, alpha and the refresh threshold")
    for name in ("rank", "window", "alpha", "threshold"):
        if f"sens_{name}" in by_name:
            doc.add(by_name[f"sens_{name}"])
        _add(doc, skipped, f"sensitivity to the {name}", lambda n=name: T.sensitivity_table(inp, n))
    doc.h(3, "Ablation: which part of the ASTKF does what")
    _add(doc, skipped, "ablation", lambda: T.ablation(inp))
    if "ablation" in by_name:
        doc.add(by_name["ablation"])
    _add(doc, skipped, "filter diagnosis", lambda: T.filter_diagnosis(inp))
    doc.h(3, "Uncertainty: does each estimator know how wrong it is?")
    _add(doc, skipped, "uncertainty", lambda: T.uncertainty(inp))
    if "consistency" in by_name:
        doc.add(by_name["consistency"])
    doc.h(3, "Identification protocol: truth vs measurement vs estimate")
    _add(doc, skipped, "protocol comparison", lambda: T.protocols(inp))
    if "protocols" in by_name:
        doc.add(by_name["protocols"])
    doc.h(3, "Forecast skill and the simulator")
    for name in ("forecast_skill", "natural_periods"):
        if name in by_name:
            doc.add(by_name[name])
    _add(doc, skipped, "natural_periods", lambda: T.natural_periods(inp))  # the figure's item


def _study(doc: Document, skipped: list, inp: Inputs, figs: list[Figure]) -> None:
    """Section 3: the Optuna study's tables and figures (or a note that there is none)."""
    if inp.study is None:
        skipped.append({"item": "Optuna study", "reason": f"no study export given ({RUN_STUDY})"})
        return
    doc.h(2, "3. Optuna study of the filter settings")
    _add(doc, skipped, "study tables", lambda: T.study_tables(inp))
    for f in figs:
        if f.name.startswith("study_"):
            doc.add(f)


def _provenance(doc: Document, skipped: list, inp: Inputs) -> None:
    """The inputs, the runs behind them and every job's resolved configuration."""
    doc.h(2, "Provenance")
    _add(doc, skipped, "provenance", lambda: T.provenance(inp))
    configs = T.configurations(inp)
    if configs:
        doc.p(
            "The resolved configuration of every job behind the numbers (as stored in the "
            "inputs: results.nc `run_config`, the analysis' `provenance_config_yaml`):"
        )
        for label, text in configs:
            doc.details(label, text)


def _add(doc: Document, skipped: list, what: str, make: Callable) -> None:
    """Add the table(s) ``make`` returns; None or an absent input: noted as left out."""
    try:
        got = make()
    except MissingInput as exc:
        skipped.append({"item": what, "reason": str(exc)})
        return
    if got is None:
        if not any(s["item"] == what for s in skipped):  # a figure of the same name said why
            skipped.append({"item": what, "reason": "the results do not vary or hold it"})
        return
    for t in got if isinstance(got, list) else [got]:
        doc.add(t)


def _protocol(res, b: dict) -> str:
    return (setting(res, b, "protocol") if b else "") or str(res.attrs.get("protocol", "?"))


def _intro(inp: Inputs, src: str) -> str:
    res = inp.results
    if res is None:
        given = ", ".join(f"{k} ({p.name})" for k, p in inp.paths.items())
        return (
            f"Built from {given} only: no estimation results, so the tables and figures that "
            'need them are listed under "Not in this report" with what to run. Nothing was '
            "simulated or estimated for the report."
        )
    b = base(res)
    n = int(np.atleast_1d(res["sample"].values).size)
    approx = (
        "The data come from the workbench's built-in simulator, a reduced-physics "
        "approximation of OpenFAST for the IEA-15MW turbine on the VolturnUS-S platform "
        "(workbench.data.simulate): differences from the paper's OpenFAST numbers are partly "
        "the simulator's. "
        if src == "builtin"
        else f"The data come from {src or 'the configured source'}. "
    )
    return (
        approx
        + f"Estimation results: {n} samples, primary filter {primary(res)}, base setting "
        + (describe_base(b) if b else "as stored")
        + f", protocol {_protocol(res, b)}. Everything below is drawn from the "
        "stored netCDF results named under Provenance; nothing was simulated or estimated "
        f"for the report. Regenerate: `{PAPER_COMMAND}` then `python -m workbench.report "
        "<sweep dir> --out reports/NAME`."
    )
