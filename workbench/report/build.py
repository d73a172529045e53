"""Assemble the report: inputs -> tables and figures -> ``index.md`` and ``index.html``.

The output directory holds ``index.md`` (figures linked from ``figures/``), ``index.html``
(self-contained: figures inlined), ``figures/*.png`` and ``report.json`` (inputs, skipped
items, timings). Files are written to a temporary directory beside the output and moved into
place at the end, so an interrupted build never leaves a half-written report.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from workbench import __version__
from workbench.reference import paper
from workbench.report import tables as T
from workbench.report.document import Document, Figure, Table
from workbench.report.inputs import PAPER_COMMAND, Inputs, load_inputs
from workbench.report.select import base, primary
from workbench.results import now_iso

#: Paper figures in the order of the paper (file stems of workbench.report.figures).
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


def build_report(
    args: list[str | Path],
    out: str | Path,
    *,
    title: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> Path:
    """Build the report from stored results.

    Parameters
    ----------
    args : list of str or Path
        Sweep directories, ``results.nc``/``analysis.nc``/``trials.nc`` files
        (:mod:`workbench.report.inputs`).
    out : str or Path
        Output directory (replaced if it exists).
    title : str, optional
        Title (default from the inputs).
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    Path
        ``out/index.html``.

    Raises
    ------
    DataError
        Missing or unusable inputs (one sentence naming what to run).
    """
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    inp = load_inputs(list(args))
    say(
        f"inputs read in {time.perf_counter() - t0:.1f} s: "
        + ", ".join(map(str, inp.paths.values()))
    )
    out = Path(out)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.", dir=out.parent))
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o777 & ~umask)  # mkdtemp makes it private; the report is for sharing
    try:
        (tmp / "figures").mkdir()
        doc, skipped = _document(inp, tmp, title, say)
        (tmp / "index.md").write_text(doc.markdown(tmp))
        (tmp / "index.html").write_text(doc.html())
        meta = {
            "inputs": {k: str(v) for k, v in inp.paths.items()},
            "tables": [t.name for t in doc.tables],
            "figures": [f.name for f in doc.figures],
            "skipped": skipped,
            "built_at": now_iso(),
            "build_s": round(time.perf_counter() - t0, 2),
            "workbench_version": __version__,
        }
        (tmp / "report.json").write_text(json.dumps(meta, indent=2) + "\n")
        if out.exists():
            shutil.rmtree(out)
        tmp.rename(out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    say(f"report built in {time.perf_counter() - t0:.1f} s: {out / 'index.html'}")
    return out / "index.html"


def _document(inp: Inputs, out: Path, title, say) -> tuple[Document, list[dict]]:
    from workbench.report.figures import make_figures

    res = inp.results
    src = str(res.attrs.get("source", ""))
    doc = Document(title or "W-DMD + ASTKF state estimation of a floating wind turbine: report")
    t = time.perf_counter()
    figs, fig_skips = make_figures(inp, out / "figures")
    by_name = {f.name: f for f in figs}
    say(f"{len(figs)} figures drawn in {time.perf_counter() - t:.1f} s")
    skipped = [{"item": n, "reason": r} for n, r in fig_skips]

    doc.p(_intro(inp, src))
    # ------------------------------------------------------------ paper reproduction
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
    for name in PAPER_FIGURES:
        if name in by_name:
            doc.add(by_name[name])
    # ------------------------------------------------------------ beyond the paper
    doc.h(2, "2. Beyond the paper")
    doc.h(3, "Sensitivity to rank, window, alpha and the refresh threshold")
    for name in ("rank", "window", "alpha", "threshold"):
        if f"sens_{name}" in by_name:
            doc.add(by_name[f"sens_{name}"])
        _add(doc, skipped, f"sensitivity to the {name}", lambda n=name: T.sensitivity_table(inp, n))
    doc.h(3, "Ablation: which part of the ASTKF does what")
    _add(doc, skipped, "ablation", lambda: T.ablation(inp))
    if "ablation" in by_name:
        doc.add(by_name["ablation"])
    doc.h(3, "Identification protocol: truth vs measurement vs estimate")
    _add(doc, skipped, "protocol comparison", lambda: T.protocols(inp))
    if "protocols" in by_name:
        doc.add(by_name["protocols"])
    doc.h(3, "Forecast skill and the simulator")
    for name in ("forecast_skill", "natural_periods"):
        if name in by_name:
            doc.add(by_name[name])
    _add(doc, skipped, "natural periods", lambda: T.natural_periods(inp))
    # ------------------------------------------------------------ study
    if inp.study is not None:
        doc.h(2, "3. Optuna study of the filter settings")
        _add(doc, skipped, "study tables", lambda: T.study_tables(inp))
        for f in figs:
            if f.name.startswith("study_"):
                doc.add(f)
    else:
        skipped.append(
            {
                "item": "Optuna study",
                "reason": "no study export given (run `python -m workbench.tune` and pass its "
                "trials.nc)",
            }
        )
    # ------------------------------------------------------------ provenance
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
    if skipped:
        doc.h(2, "Not in this report")
        doc.add(
            Table(
                "skipped",
                "Items left out, and what to run for them",
                ["item", "reason"],
                [[s["item"], s["reason"]] for s in skipped],
            )
        )
    return doc, skipped


def _add(doc: Document, skipped: list, what: str, make: Callable) -> None:
    """Add the table(s) ``make`` returns; None means the inputs do not cover it (noted)."""
    got = make()
    if got is None:
        skipped.append({"item": what, "reason": "the results do not vary or hold it"})
        return
    for t in got if isinstance(got, list) else [got]:
        doc.add(t)


def _protocol(res, b: dict) -> str:
    from workbench.report.select import setting

    return (setting(res, b, "protocol") if b else "") or str(res.attrs.get("protocol", "?"))


def _intro(inp: Inputs, src: str) -> str:
    res = inp.results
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
        + (f"point `{b['point']}`" if b else "as stored")
        + f", protocol {_protocol(res, b)}. Everything below is drawn from the "
        "stored netCDF results named under Provenance; nothing was simulated or estimated "
        f"for the report. Regenerate: `{PAPER_COMMAND}` then `python -m workbench.report "
        "<sweep dir> --out reports/NAME`."
    )


__all__ = ["PAPER_FIGURES", "Figure", "build_report"]
