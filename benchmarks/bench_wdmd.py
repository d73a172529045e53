"""Time the fast W-DMD against per-window refits on the same data, in one process.

Data: sample S5 (DLC2) from the built-in simulator, the 16 noisy measured states and the 2
inputs z-scored as method.md §1; windows of L = 100 snapshots, step 1, 3900 consecutive windows
(the paper's 100 s at 40 Hz), rank 6 (the paper's). References: a loop of ``pydmd.DMDc``
refits (Proctor form, full-state A = U^ A~ U^*, B) and a loop of ``numpy.linalg.lstsq`` refits
(projected least squares). Prints microseconds per window and the speed-up.

    python benchmarks/bench_wdmd.py [--windows 3900] [--rank 6] [--workers N]
"""

from __future__ import annotations

import argparse
import os
import platform
import time

import numpy as np

from workbench.data import Scaler, input_matrix, load_sample, state_matrix
from workbench.models.windowed import WindowConfig, WindowedDMDc


def _pydmd_loop(x: np.ndarray, u: np.ndarray, ends: np.ndarray, length: int, rank: int) -> None:
    from pydmd import DMDc

    for e in ends:
        s = e - length + 1
        d = DMDc(svd_rank=rank, svd_rank_omega=-1)
        d.fit(x[:, s : e + 1], u[:, s:e])
        basis = d.basis
        _ = basis @ d.operator.as_numpy_array @ basis.T.conj(), d.B


def _lstsq_loop(x: np.ndarray, u: np.ndarray, ends: np.ndarray, length: int, rank: int) -> None:
    n = x.shape[0]
    for e in ends:
        s = e - length + 1
        om = np.vstack([x[:, s:e], u[:, s:e]])
        xp = x[:, s + 1 : e + 1]
        theta = np.linalg.lstsq(om.T, xp.T, rcond=None)[0].T
        uh = np.linalg.svd(xp, full_matrices=False)[0][:, :rank]
        p = uh @ uh.T
        _ = p @ theta[:, :n] @ p, p @ theta[:, n:]


def best_of(fn, repeat: int) -> float:
    times = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=3900)
    ap.add_argument("--rank", type=int, default=6)
    ap.add_argument("--length", type=int, default=100)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    ds = load_sample("S5", history_s=args.windows / 40 + 10)
    y = state_matrix(ds, "measurement")
    uin = input_matrix(ds)
    x = Scaler.fit(y).transform(y).T
    u = Scaler.fit(uin).transform(uin).T
    cfg = WindowConfig(length=args.length, rank=args.rank, method="proctor")
    w = WindowedDMDc(x, u, cfg, 0.025, workers=args.workers)
    ends = w.ends()[: args.windows]
    k = ends.size
    print(
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python "
        f"{platform.python_version()}, numpy {np.__version__}; workers {w.workers}"
    )
    print(f"{k} windows, L = {args.length}, rank {args.rank}, 16 states, 2 inputs")
    t_fast = best_of(lambda: w.identify(ends), args.repeat)
    w1 = WindowedDMDc(x, u, cfg, 0.025, workers=1)
    t_fast1 = best_of(lambda: w1.identify(ends), args.repeat)
    t_pydmd = best_of(lambda: _pydmd_loop(x, u, ends, args.length, args.rank), 1)
    t_lstsq = best_of(lambda: _lstsq_loop(x, u, ends, args.length, args.rank), 1)
    us = 1e6 / k
    print(f"fast W-DMD ({w.workers} threads): {t_fast * us:8.1f} us/window")
    print(f"fast W-DMD (1 thread):   {t_fast1 * us:8.1f} us/window")
    print(
        f"PyDMD DMDc refit loop:   {t_pydmd * us:8.1f} us/window   speed-up "
        f"{t_pydmd / t_fast:5.1f}x ({t_pydmd / t_fast1:4.1f}x single-threaded)"
    )
    print(
        f"numpy lstsq refit loop:  {t_lstsq * us:8.1f} us/window   speed-up "
        f"{t_lstsq / t_fast:5.1f}x"
    )


if __name__ == "__main__":
    main()
