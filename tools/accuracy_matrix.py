"""Kalman/Measure RMSE ratio over the whole DLC matrix, per protocol, beside the paper's.

For all 32 samples at rank 6 (L = 100, the four filter variants with the paper's constants),
runs the estimation under the ``truth`` protocol (the paper's apparent, optimistic one) — with
the minimum-norm least squares of method.md and with a tiny ridge (1e-4) that makes its nearly
collinear clean-state windows well posed — and under the causal ``measurement`` protocol, and
prints the ratio of the overall RMSE (8 displacement channels) of each filter to that of the
raw measurement, beside the paper's Table 3 ratio.

    python tools/accuracy_matrix.py
"""

from __future__ import annotations

import time

import numpy as np
from rich.console import Console
from rich.table import Table

from workbench.data import generate_records, sample_ids
from workbench.estimate import EstimationConfig, estimate
from workbench.models.windowed import WindowConfig
from workbench.reference import paper

RUNS = [("truth", 0.0), ("truth", 1e-4), ("measurement", 0.0)]
FILTERS = ("astkf", "sage_husa", "kf")


def main() -> None:
    con = Console(width=160)
    generate_records()
    ids = sample_ids()
    t3 = paper()["table3"]["rows"]
    paper_ratio = np.array([t3[s]["kalman"] / t3[s]["measure"] for s in ids])
    results = {}
    for prot, ridge in RUNS:
        cfg = EstimationConfig(
            protocol=prot, keep_series=False, model=WindowConfig(rank=6, ridge=ridge)
        )
        t0 = time.perf_counter()
        ds = estimate(ids, cfg)
        con.print(
            f"{prot} (ridge {ridge:g}): {len(ids)} samples in {time.perf_counter() - t0:.1f} s"
        )
        results[(prot, ridge)] = {
            f: ds["ratio_to_measure"].sel(estimator=f).values
            for f in FILTERS + ("rts", "dmd_prior")
        }
    tab = Table(title="Filter / Measure overall RMSE (8 displacement channels), rank 6, L = 100")
    for col in ("sample", "DLC", "paper"):
        tab.add_column(col, justify="right" if col == "paper" else "left")
    for prot, ridge in RUNS:
        for f in FILTERS:
            tab.add_column(f"{prot}{' r' if ridge else ''} {f}", justify="right")
    for i, s in enumerate(ids):
        row = [s, str(ds["dlc"].values[i]), f"{paper_ratio[i]:.3f}"]
        for key in RUNS:
            row += [f"{results[key][f][i]:.3f}" for f in FILTERS]
        tab.add_row(*row)
    con.print(tab)
    con.print(
        f"paper (ASTKF): mean {paper_ratio.mean():.3f}, range {paper_ratio.min():.3f}-"
        f"{paper_ratio.max():.3f}"
    )
    for key in RUNS:
        for f in FILTERS + ("rts",):
            r = results[key][f]
            con.print(
                f"{key[0]:11s} ridge {key[1]:<6g} {f:9s}: mean {r.mean():.3f}, range "
                f"{r.min():.3f}-{r.max():.3f}; <= paper on {int((r <= paper_ratio).sum())}"
                f"/32; < 0.3 on {int((r < 0.3).sum())}/32"
            )


if __name__ == "__main__":
    main()
