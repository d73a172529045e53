"""Sensitivity figures: the overall RMSE against one swept setting, ``sens_<setting>``.

One figure per setting of :data:`SETTINGS` (the DMDc rank, the identification window, the
filter's alpha and the model refresh rule): boxes of the measurement's, the DMD prior's and the
primary filter's overall RMSE over the samples common to every value of the setting, the other
settings at the base point.
"""

from __future__ import annotations

from functools import partial
from pathlib import Path

from workbench.report.document import Figure
from workbench.report.figures.common import (
    COLORS,
    Skip,
    boxes,
    describe,
    estimator_label,
    figure,
    need_results,
    new_figure,
    save,
    source_note,
    span_text,
)
from workbench.report.inputs import PAPER_COMMAND, Inputs
from workbench.report.select import base, common_samples, overall, primary, sensitivity

#: The swept settings with a figure ``sens_<setting>`` each, and the label of their axis.
SETTINGS = {
    "rank": "DMDc rank",
    "window": "identification window (snapshots)",
    "alpha": "forgetting / significance alpha",
    "threshold": "model refresh rule",
}


def _sens(inputs: Inputs, out_dir: Path, name: str) -> Figure:
    """Overall RMSE against the setting ``name`` (spread over samples): ``sens_<name>``."""
    res = need_results(inputs)
    fig_name = f"sens_{name}"
    pairs = sensitivity(res, name)
    if name == "threshold":  # the base rule (refresh every) first
        pairs = sorted(pairs, key=lambda p: p[0].startswith("threshold"))
    if len(pairs) < 2:
        raise Skip(
            f"the results do not vary the {name}: run `{PAPER_COMMAND}` "
            f"(or `python -m workbench +sweep={name}`)."
        )
    prim = primary(res)
    ests = [e for e in ("measure", "dmd_prior", prim) if e in res["estimator"].values]
    sels = [s for _, s in pairs]
    keep = common_samples(res, sels, prim)
    if not keep:
        raise Skip(f"no sample has a {prim} result at every {name}: run `{PAPER_COMMAND}`.")
    groups = []
    for sel in sels:
        row = []
        for e in ests:
            v = overall(res, sel, e)
            row.append(v.sel(sample=[s for s in keep if s in v["sample"].values]).values)
        groups.append(row)
    fig, ax = new_figure(1, 1, (max(6.0, 1.6 * len(pairs) + 2), 4.6))
    a = ax[0, 0]
    boxes(a, groups, [estimator_label(e) for e in ests], [COLORS.get(e, "tab:gray") for e in ests])
    a.set_xticks(range(len(pairs)), [lab for lab, _ in pairs])
    a.set(xlabel=SETTINGS[name], ylabel="overall RMSE, 8 displacement channels (normalized, -)")
    a.set_ylim(bottom=0)
    a.grid(axis="y", alpha=0.3)
    a.set_title(f"{name} sensitivity over {len(keep)} common samples", fontsize=10)
    base_sel = base(res)
    cap = (
        f"Overall RMSE (8 displacement channels, normalized units) of the measurement, the DMD "
        f"prior and {estimator_label(prim)} against the {name}, boxes over the {len(keep)} samples "
        f"common to all settings ({span_text(keep)}; dots: individual samples); the other settings "
        f"as {describe(res, base_sel)}." + source_note(res)
    )
    return save(fig, out_dir, fig_name, cap)


for _setting in SETTINGS:  # one registry entry per setting: sens_rank, sens_window, ...
    figure(f"sens_{_setting}")(partial(_sens, name=_setting))
