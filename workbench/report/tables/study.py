"""The Optuna study's tables: tuned vs default on train and held-out samples, the best trial."""

from __future__ import annotations

import json

from workbench.report.document import Table
from workbench.report.inputs import Inputs
from workbench.report.tables.common import scalar


def study_tables(inp: Inputs) -> list[Table]:
    """The Optuna study: tuned vs default on train and held-out samples, and the best settings.

    Parameters
    ----------
    inp : Inputs
        Report inputs (a study export).

    Returns
    -------
    list of Table
        Empty without a study.
    """
    st = inp.study
    if st is None:
        return []
    out = []
    summary = json.loads(st.attrs.get("summary", "{}") or "{}")
    if "heldout_rmse" in st:
        h = st["heldout_rmse"]
        rows = [
            [
                str(s),
                scalar(h.sel(setting=s, split="train")),
                scalar(h.sel(setting=s, split="test")),
            ]
            for s in map(str, h["setting"].values)
        ]
        ntr = st.sizes.get("train_sample", 0)
        nte = st.sizes.get("test_sample", 0)
        out.append(
            Table(
                "study_heldout",
                f"Optuna study {st.attrs.get('study_name', '')}: tuned vs default",
                ["settings", f"train ({ntr} samples)", f"held-out ({nte} samples)"],
                rows,
                "Mean overall RMSE of the primary filter (8 displacement channels). The study "
                "tuned on the train samples only; the held-out samples were never seen by it.",
            )
        )
    states = [str(s) for s in st["state"].values] if "state" in st else []
    params = [str(v)[6:] for v in st.data_vars if str(v).startswith("param_")]
    best = summary.get("best_trial")
    if best is not None and params:
        trow = st.sel(trial=best)
        rows = [[p, str(trow[f"param_{p}"].values)] for p in params]
        out.append(
            Table(
                "study_best",
                f"Best trial {best} of {len(states)} ({states.count('COMPLETE')} complete, "
                f"{states.count('PRUNED')} pruned)",
                ["parameter", "value"],
                rows,
                f"Ready to use: `python -m workbench {summary.get('best_overrides', '')}`",
            )
        )
    return out
