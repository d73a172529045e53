"""Per-step latency of the streaming Estimator.step over a 60 s replay of S5 (the live budget).

A digital twin at 40 Hz has 25 ms per sample; the goal for the estimator is p99 <= 2 ms per
step, so that it takes a small part of the budget on a shared machine. The replay is the
default stretch of ``python -m workbench.live``: S5 on the built-in simulator, 20 s of history
and the 40 s analysis segment (2400 samples, physical units, the batch path's scalers); W-DMD
rank 6, L = 100, 16 states, ASTKF and KF, refresh ``every`` (a new model every step, the
paper's) and ``threshold`` (a new model when the trailing forecast error exceeds its
calibrated threshold). Each timed call of a contender is one whole replay with a fresh
estimator, each ``Estimator.step`` call timed on its own (``time.perf_counter_ns``); the
statistics pool the filtered steps (k >= L) of every timed round; the start-up step (k = L - 1:
the first model and the filter's initialisation) is reported apart and the warm-up steps
(appending to the window) not at all. Rounds are interleaved (astkf/every, kf/every,
astkf/threshold, kf/threshold, astkf/every, ...) after one untimed warm-up replay of each.

Each step's wall time and its thread CPU time (``time.thread_time_ns``) are both kept: on a
loaded machine the wall-time tail is time the process waits for a core (the CPU-time tail
stays low), which the load average printed with the numbers tells. ``--paced`` sleeps to the
record's 40 Hz between steps, as ``python -m workbench.live --realtime`` does (a minute per
replay: with the default rounds about 25 minutes, at a few percent of one core).

    python benchmarks/bench_live.py [--repeat 5] [--threads N] [--quick] [--paced]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from _harness import add_common_args, interleave, limit_threads, print_footer, print_header, rounds

from workbench.data import DT
from workbench.filters.settings import preset
from workbench.live import estimator_for, load_stretch
from workbench.models.windowed import WindowConfig

_ROUNDS = {"repeat": 5, "quick_repeat": 3}  # timed rounds: default, --quick
GOAL_P99_MS = 2.0
BUDGET_MS = 25.0  # one sample at 40 Hz


def _contender(stretch, window, settings, out: list, paced: bool) -> Callable[[], None]:
    """A zero-argument call replaying the stretch; appends (wall s, CPU s, refreshed)."""
    y, u, n = stretch.y, stretch.u, stretch.n_steps

    def run() -> None:
        est = estimator_for(stretch, window, settings)
        wall, cpu, refreshed = np.empty(n), np.empty(n), np.zeros(n, bool)
        t0 = time.perf_counter()
        for k in range(n):
            if paced:
                time.sleep(max(0.0, t0 + k * DT - time.perf_counter()))
            t, c = time.perf_counter_ns(), time.thread_time_ns()
            est.step(y[k], u[k])
            cpu[k], wall[k] = time.thread_time_ns() - c, time.perf_counter_ns() - t
            refreshed[k] = est.info.refreshed
        out.append((wall * 1e-9, cpu * 1e-9, refreshed))

    return run


def _line(name: str, runs: list, big_l: int) -> str:
    """Pooled wall-time percentiles of the filtered steps, per-round p99 range, start-up."""
    lat = np.concatenate([r[0][big_l:] for r in runs]) * 1e3
    p50, p90, p99 = np.percentile(lat, [50, 90, 99])
    per_round = [np.percentile(r[0][big_l:], 99) * 1e3 for r in runs]
    start = np.median([r[0][big_l - 1] for r in runs]) * 1e3
    verdict = "meets" if p99 <= GOAL_P99_MS else "MISSES"
    return (
        f"{name:<16} wall p50 {p50:6.3f}  p90 {p90:6.3f}  p99 {p99:6.3f} (per round "
        f"{min(per_round):.3f}-{max(per_round):.3f})  max {lat.max():7.3f} ms; start-up "
        f"{start:.1f} ms; {verdict} p99 <= {GOAL_P99_MS:g} ms ({100 * p99 / BUDGET_MS:.1f}% "
        f"of the 25 ms budget)"
    )


def _cpu_line(name: str, runs: list, big_l: int) -> str:
    """Pooled CPU-time percentiles and the refresh split."""
    cpu = np.concatenate([r[1][big_l:] for r in runs]) * 1e3
    ref = np.concatenate([r[2][big_l:] for r in runs])
    p50, p90, p99 = np.percentile(cpu, [50, 90, 99])
    split = f"p50 refresh steps {np.median(cpu[ref]):.3f}" if ref.any() else "no refresh"
    if (~ref).any():
        split += f", others {np.median(cpu[~ref]):.3f}"
    return (
        f"{'':<16} CPU  p50 {p50:6.3f}  p90 {p90:6.3f}  p99 {p99:6.3f}  max {cpu.max():7.3f} "
        f"ms; refreshes {int(ref.sum()) // len(runs)}/{ref.size // len(runs)} per replay "
        f"({split} ms)"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    add_common_args(ap, **_ROUNDS)
    ap.add_argument(
        "--paced", action="store_true", help="sleep to the record's 40 Hz between steps"
    )
    args = ap.parse_args()
    repeat = rounds(args, **_ROUNDS)
    with limit_threads(args.threads):
        print_header(args.threads)
        runs: dict[str, list] = {}
        contenders = {}
        for refresh in ("every", "threshold"):
            window = WindowConfig(window=100, rank=6, refresh=refresh)
            stretch = load_stretch("S5", window, preset("astkf"))
            for name in ("astkf", "kf"):
                key = f"{name}/{refresh}"
                runs[key] = []
                contenders[key] = _contender(stretch, window, preset(name), runs[key], args.paced)
        print(
            f"S5 built-in, {stretch.time[0]:.0f}-{stretch.time[-1] + 0.025:.0f} s: "
            f"{stretch.n_steps} steps, 16 states, rank 6, L = 100; "
            + ("paced at 40 Hz" if args.paced else "as fast as it goes (unpaced)")
        )
        interleave(contenders, repeat)
        print(
            f"{repeat} interleaved rounds after one warm-up replay each; latency of "
            f"Estimator.step over the {stretch.n_steps - 100} filtered steps of each round, ms:"
        )
        for key, rs in runs.items():
            print(_line(key, rs[1:], 100))  # rs[0]: the warm-up replay
            print(_cpu_line(key, rs[1:], 100))
    print_footer()


if __name__ == "__main__":
    main()
