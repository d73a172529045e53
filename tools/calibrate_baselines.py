"""Choose the naive baselines' single parameters on DLC1-DLC4 and show them on all eight.

For each of the kinematic KF (q), the random-walk KF (q) and the causal low-pass (cut-off),
scores a grid on the 16 samples S1-S16 (DLC1-DLC4) of the OpenFAST records with the default
sensor model (sigma = 0.5, every state measured), picks the value with the lowest mean
Kalman/Measure ratio (overall RMSE of the 8 displacement channels over the raw measurement's),
and reports that frozen value on all 32 samples. The chosen values are what
``conf/config.yaml`` holds under ``baseline:``; nothing is tuned on DLC5-DLC8.

    python tools/calibrate_baselines.py [--dir ../shared/data/openfast-iea15] [--builtin]
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

from workbench.baselines.naive import kinematic_kf, lowpass, random_walk_kf
from workbench.data import OpenFASTSource, SensorModel, sample_ids, shared_records
from workbench.data.prepared import full_noise, prepare
from workbench.data.schema import DISPLACEMENTS, DT, STATES
from workbench.metrics import overall_rmse

GRIDS = {
    "kinematic_kf": np.geomspace(0.01, 100, 21),
    "random_walk_kf": np.geomspace(0.1, 1000, 21),
    "lowpass": np.geomspace(0.05, 5, 21),
}
DISP = [STATES.index(s) for s in DISPLACEMENTS]


def _run(name: str, p, value: float) -> np.ndarray:
    r = full_noise(p.r_diag, np.array([s in SensorModel().measured for s in STATES]), fill=1.0)
    if name == "kinematic_kf":
        return kinematic_kf(p.ys, r, p.mean, p.std, DT, value)[0]
    if name == "random_walk_kf":
        return random_walk_kf(p.ys, r, DT, value)[0]
    return lowpass(p.ys, DT, value)


def _ratio(est: np.ndarray, p) -> float:
    seg = p.seg
    num = overall_rmse(est[seg], p.xs[seg], DISP)
    return float(num / overall_rmse(p.ys[seg], p.xs[seg], DISP))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    default = os.environ.get("WORKBENCH_OPENFAST_DIR", "../shared/data/openfast-iea15")
    ap.add_argument("--dir", default=default, help="OpenFAST records DLC1..DLC8")
    ap.add_argument("--builtin", action="store_true", help="the built-in simulator instead")
    args = ap.parse_args()
    source = None if args.builtin else OpenFASTSource(Path(args.dir))
    ids = sample_ids()
    with shared_records(ids, source):
        preps = [prepare(s, source, SensorModel(), history_s=20.0) for s in ids]
    train = [i for i, s in enumerate(ids) if int(s[1:]) <= 16]
    print(f"data: {'built-in simulator' if args.builtin else args.dir}; train S1-S16, then all")
    for name, grid in GRIDS.items():
        scores = np.array(
            [[_ratio(_run(name, preps[i], v), preps[i]) for i in train] for v in grid]
        )
        best = int(np.argmin(scores.mean(axis=1)))
        print(f"\n{name}: mean ratio on S1-S16 over the grid")
        for v, m in zip(grid, scores.mean(axis=1), strict=True):
            print(f"  {v:9.4g}  {m:.4f}{'  <- chosen' if v == grid[best] else ''}")
        every = np.array([_ratio(_run(name, p, grid[best]), p) for p in preps])
        print(
            f"  frozen {grid[best]:.4g}: all 32 mean {every.mean():.4f} "
            f"(min {every.min():.3f}, max {every.max():.3f})"
        )


if __name__ == "__main__":
    main()
