"""Compare identification options under the honest (measurement) protocol over the matrix.

For all 32 samples: the Kalman/Measure ratio of the overall RMSE (8 displacement channels) of
each identification option (conf/model/*.yaml) under the causal measurement protocol, beside
the paper's apparent truth protocol, the bootstrap (estimate) protocol, the physics baseline
(a KF on the simulator's own linearisation) and the paper's Table 3 ratio; plus the
identification cost per refresh. Filters: the paper's constants; the table shows the
Sage–Husa variant (the best causal family here) and the summary also ASTKF and KF.

    python tools/identification_comparison.py [--samples S1 S5 ...]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from hydra import compose, initialize_config_dir
from rich.console import Console
from rich.table import Table

from workbench.config import conf_dir as _conf_dir
from workbench.config import estimation_config_from_cfg
from workbench.data import (
    Scaler,
    generate_records,
    input_matrix,
    load_sample,
    sample_ids,
    state_matrix,
)
from workbench.estimate import EstimationConfig, estimate
from workbench.models.windowed import WindowConfig, WindowedDMDc
from workbench.reference import paper

OPTIONS = ["wdmd", "wdmd_long", "bcls", "iv", "tls", "iv_kinematic", "bcls_kinematic"]
FILTERS = ("sage_husa", "astkf", "kf")


def window_config(name: str) -> tuple[WindowConfig, float]:
    """The W-DMD settings of a model option and the record it needs before the segment."""
    with initialize_config_dir(_conf_dir(), version_base=None):
        cfg = compose("config", overrides=[f"model={name}"])
    return estimation_config_from_cfg(cfg).model, max(20.0, float(cfg.model.min_history_s))


def refresh_cost(wc: WindowConfig) -> float:
    """Seconds to identify one window of S5 measurements with this option."""
    ds = load_sample("S5", history_s=wc.window / 40 + 5)
    y = state_matrix(ds, "measurement")
    x = Scaler.fit(y).transform(y).T
    u = input_matrix(ds).T
    u = (u - u.mean(1, keepdims=True)) / u.std(1, keepdims=True)
    end = x.shape[1] - 1
    w = WindowedDMDc(x, u, wc, 0.025, workers=1, r_diag=np.full(16, 0.2), scale=np.ones(16))
    count = 1000 if wc.fast else 3  # the robust methods fit long windows one by one
    t = time.perf_counter()
    w.identify(np.arange(end - count + 1, end + 1))
    return (time.perf_counter() - t) / count


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", nargs="*", default=None)
    args = ap.parse_args()
    con = Console(width=190)
    generate_records()
    ids = args.samples or sample_ids()
    t3 = paper()["table3"]["rows"]
    paper_ratio = np.array([t3[s]["kalman"] / t3[s]["measure"] for s in ids])
    cols: dict[str, dict[str, np.ndarray]] = {}
    costs: dict[str, float] = {}
    runs = [("truth (paper)", "wdmd", "truth"), ("bootstrap", "wdmd", "estimate")] + [
        (name, name, "measurement") for name in OPTIONS
    ]
    physics = None
    for label, model, protocol in runs:
        wc, hist = window_config(model)
        t0 = time.perf_counter()
        ds = estimate(
            ids,
            EstimationConfig(
                model=wc,
                protocol=protocol,
                history_s=hist,
                keep_series=False,
                physics=physics is None,
            ),
        )
        r = ds["ratio_to_measure"]
        cols[label] = {f: r.sel(estimator=f).values for f in FILTERS}
        if physics is None:
            physics = r.sel(estimator="physics_kf").values
        costs[label] = refresh_cost(wc) if protocol == "measurement" else np.nan
        con.print(f"{label}: {time.perf_counter() - t0:.1f} s")
    tab = Table(title="Sage-Husa / Measure overall RMSE (8 displacement channels), all samples")
    for c in ["sample", "DLC", "paper", "physics_kf", *cols]:
        tab.add_column(c, justify="left" if c in ("sample", "DLC") else "right")
    for i, s in enumerate(ids):
        tab.add_row(
            s,
            str(ds["dlc"].values[i]),
            f"{paper_ratio[i]:.3f}",
            f"{physics[i]:.3f}",
            *[f"{cols[c]['sage_husa'][i]:.3f}" for c in cols],
        )
    con.print(tab)
    summ = Table(title="Summary: mean (min-max) ratio to the measurement; identification cost")
    for c in ("option", "protocol", *FILTERS, "best / physics", "cost per refresh"):
        summ.add_column(c, justify="left" if c in ("option", "protocol") else "right")
    pm = physics.mean()
    summ.add_row("paper's ASTKF", "truth?", f"{paper_ratio.mean():.3f}", "", "", "", "")
    summ.add_row(
        "physics_kf",
        "linearisation",
        f"{pm:.3f} ({physics.min():.3f}-{physics.max():.3f})",
        "",
        "",
        "1.00",
        "",
    )
    for (label, _, protocol), c in zip(runs, cols, strict=True):
        vals = [cols[c][f] for f in FILTERS]
        best = min(v.mean() for v in vals)
        cost = costs[c]
        summ.add_row(
            label,
            protocol,
            *[f"{v.mean():.3f} ({v.min():.3f}-{v.max():.3f})" for v in vals],
            f"{best / pm:.2f}",
            "" if np.isnan(cost) else f"{cost * 1e3:.2f} ms",
        )
    con.print(summ)


if __name__ == "__main__":
    main()
