"""Time our ASTKF step against a filterpy KF step, unbatched and batched, in one process.

16 states, 16 measurements (H = I), 2 inputs, a fixed random stable model; filterpy's
``KalmanFilter.predict`` + ``update`` is the reference. Prints microseconds per step of our KF
and ASTKF for one run, and the amortised microseconds per run-step when many runs are batched
(e.g. 32 samples x 4 filter variants = 128 runs).

    python benchmarks/bench_filter.py [--steps 3000] [--batch 1 8 32 128 512]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np
from filterpy.kalman import KalmanFilter

from workbench.filters import PRESETS, run_filters
from workbench.filters.kalman import fixed_model


def _system(n=16, m=2, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = 0.97 * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    q, r = 0.01 * np.eye(n), 0.2 * np.eye(n)
    x = np.zeros((4000, n))
    u = rng.standard_normal((4000, m))
    for k in range(1, 4000):
        x[k] = a @ x[k - 1] + b @ u[k - 1] + 0.1 * rng.standard_normal(n)
    y = x + np.sqrt(0.2) * rng.standard_normal(x.shape)
    return a, b, q, r, y, u


def _ours(a, b, q, r, y, u, name, batch, steps):
    n = a.shape[0]
    yb = np.repeat(y[None, :steps], batch, 0)
    ub = np.repeat(u[None, :steps], batch, 0)
    t = time.perf_counter()
    run_filters(
        yb,
        ub,
        np.eye(n),
        [PRESETS[name]] * batch,
        fixed_model(a, b),
        x0=np.zeros((batch, n)),
        p0=np.repeat(np.eye(n)[None], batch, 0),
        q0=np.repeat(q[None], batch, 0),
        r0=np.repeat(r[None], batch, 0),
        start=1,
        dt=0.025,
    )
    return (time.perf_counter() - t) / (steps - 1) * 1e6


def _filterpy(a, b, q, r, y, u, steps):
    n = a.shape[0]
    kf = KalmanFilter(dim_x=n, dim_z=n, dim_u=b.shape[1])
    kf.F, kf.B, kf.H, kf.Q, kf.R = a, b, np.eye(n), q, r
    t = time.perf_counter()
    for k in range(1, steps):
        kf.predict(u=u[k - 1])
        kf.update(y[k])
    return (time.perf_counter() - t) / (steps - 1) * 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=3000)
    ap.add_argument("--batch", type=int, nargs="+", default=[1, 8, 32, 128, 512])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    a, b, q, r, y, u = _system()
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; 16 states, 16 measurements"
    )
    fp = min(_filterpy(a, b, q, r, y, u, args.steps) for _ in range(args.repeat))
    kf1 = min(_ours(a, b, q, r, y, u, "kf", 1, args.steps) for _ in range(args.repeat))
    as1 = min(_ours(a, b, q, r, y, u, "astkf", 1, args.steps) for _ in range(args.repeat))
    print(f"filterpy KF step:        {fp:7.1f} us")
    print(f"our KF step (1 run):     {kf1:7.1f} us  ({kf1 / fp:.2f} x filterpy)")
    print(f"our ASTKF step (1 run):  {as1:7.1f} us  ({as1 / fp:.2f} x filterpy; goal <= 2)")
    for bs in args.batch:
        if bs == 1:
            continue
        steps = max(200, args.steps // max(1, bs // 32))
        t = min(_ours(a, b, q, r, y, u, "astkf", bs, steps) for _ in range(args.repeat))
        print(
            f"ASTKF batched x{bs:<4d}      {t / bs:7.2f} us per run-step  "
            f"({as1 / (t / bs):.1f} x cheaper than unbatched; goal >= 5)"
        )


if __name__ == "__main__":
    main()
