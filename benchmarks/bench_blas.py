"""BLAS threads and the W-DMD: held at one thread while it solves (the default) or left as found.

Each cell of the table runs in a fresh process (spawned), so that nothing one setting leaves
behind in OpenBLAS (its thread pool, a limit) reaches the other; the cells alternate between the
two settings round after round. A cell times, on sample S5's 16 measured states and 2 inputs
(z-scored, rank 6, Proctor's DMDc):

* a 16 x 1599 SVD before the W-DMD ran (numpy, BLAS as found),
* W-DMD identify over ``--windows`` consecutive windows at L = 400 with one worker, then at
  L = 100 and L = 400 with the default pool (microseconds per window; a short warm-up call
  each),
* the same SVD right after the pool ran, with BLAS as found and under a one-thread limit.

Both settings run once with no load added by the benchmark ("idle": other users of the machine
still count, see the load averages) and once under ``--load`` busy processes that it spawns
itself (each multiplying 300 x 300 matrices with single-threaded BLAS for the whole phase).
Each measurement is called up to three times per cell (no further call once one has taken
6 s). Prints, per setting and phase, the median and min-max over all timed calls.

    python benchmarks/bench_blas.py [--windows 2000] [--rounds 3] [--load 2] [--quick]
"""

from __future__ import annotations

import argparse
import contextlib
import multiprocessing as mp
import sys
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np
from _harness import Timing, print_footer, print_header, print_load

SETTINGS = {"held at 1 (default)": 1, "as found": None}
_SVD_SHAPE = (16, 1599)
_CALLS = 3  # timed calls of each measurement in a cell, at most
_BUDGET_S = 6.0  # no further call of a measurement once it has taken this long in a cell


def _busy(stop) -> None:
    """Multiply matrices with single-threaded BLAS until ``stop`` is set (a load process)."""
    from threadpoolctl import threadpool_limits

    a = np.random.default_rng(0).standard_normal((300, 300))
    with threadpool_limits(limits=1, user_api="blas"):
        while not stop.is_set():
            a = a @ a
            a /= np.abs(a).max()


@contextlib.contextmanager
def _load(procs: int):
    """``procs`` busy processes for the duration of the block (none for 0)."""
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    workers = [ctx.Process(target=_busy, args=(stop,), daemon=True) for _ in range(procs)]
    for p in workers:
        p.start()
    time.sleep(2.0 if procs else 0.0)  # let them start before timing
    try:
        yield
    finally:
        stop.set()
        for p in workers:
            p.join(timeout=10)
            if p.is_alive():
                p.terminate()


def _timed(fn, scale: float) -> list[float]:
    """Up to ``_CALLS`` timed calls of ``fn`` (fewer once ``_BUDGET_S`` is spent), times scale."""
    out: list[float] = []
    start = time.perf_counter()
    while len(out) < _CALLS and time.perf_counter() - start < _BUDGET_S:
        t = time.perf_counter()
        fn()
        out.append((time.perf_counter() - t) * scale)
    return out


def _svd_ms(a: np.ndarray) -> list[float]:
    return _timed(lambda: np.linalg.svd(a, full_matrices=False), 1e3)


def _identify_us(w, ends: np.ndarray) -> list[float]:
    w.identify(ends[:50])  # warm-up (a short one: as found, under load, a call takes minutes)
    return _timed(lambda: w.identify(ends), 1e6 / ends.size)


def _cell(threads: int | None, x: np.ndarray, u: np.ndarray, windows: int) -> dict:
    """One fresh process: every measurement under one setting of ``BLAS_THREADS``."""
    from threadpoolctl import threadpool_limits

    from workbench.models import windowed
    from workbench.models.windowed import WindowConfig, WindowedDMDc

    windowed.BLAS_THREADS = threads
    a = np.random.default_rng(1).standard_normal(_SVD_SHAPE)
    res = {"SVD 16x1599 before the W-DMD, ms": _svd_ms(a)}
    for length, workers in ((400, 1), (100, None), (400, None)):
        cfg = WindowConfig(window=length, rank=6, method="proctor")
        w = WindowedDMDc(x, u, cfg, 0.025, workers)
        key = f"identify L={length}, {w.workers} worker(s), us/window"
        res[key] = _identify_us(w, w.ends()[:windows])
    res["SVD after the pool, BLAS as found, ms"] = _svd_ms(a)
    with threadpool_limits(limits=1, user_api="blas"):
        res["SVD after the pool, BLAS limited to 1, ms"] = _svd_ms(a)
    return res


def _phase(name: str, procs: int, rounds: int, data: tuple) -> dict[str, dict[str, list]]:
    """All rounds of one phase (the settings alternating), each cell in a fresh process."""
    out: dict[str, dict[str, list]] = {s: {} for s in SETTINGS}
    with _load(procs):
        print_load(f"at the start of '{name}' ({procs} busy processes added)")
        for _ in range(rounds):
            for setting, threads in SETTINGS.items():
                with ProcessPoolExecutor(1, mp_context=mp.get_context("spawn")) as ex:
                    res = ex.submit(_cell, threads, *data).result()
                for key, vals in res.items():
                    out[setting].setdefault(key, []).extend(vals)
        print_load(f"at the end of '{name}'")
    return out


def _table(results: dict[str, dict[str, dict[str, list]]]) -> None:
    print("median (min-max) over all timed calls:")
    for phase, by_setting in results.items():
        print(f"\n[{phase}]")
        keys = next(iter(by_setting.values())).keys()
        print(f"  {'':46s}" + "".join(f"{s:>30s}" for s in by_setting))
        for key in keys:
            cells = [Timing(tuple(by_setting[s][key])) for s in by_setting]
            digits = 2 if key.endswith("ms") else 0
            row = "".join(f"{_show(c, digits):>30s}" for c in cells)
            print(f"  {key:46s}{row}")


def _show(t: Timing, digits: int) -> str:
    return f"{t.median:.{digits}f} ({min(t.values):.{digits}f}-{max(t.values):.{digits}f})"


def _data(windows: int) -> tuple[np.ndarray, np.ndarray, int]:
    from workbench.data import Scaler, input_matrix, load_sample, state_matrix

    ds = load_sample("S5", history_s=(windows + 400) / 40 + 5)
    y = state_matrix(ds, "measurement")
    uin = input_matrix(ds)
    x = np.ascontiguousarray(Scaler.fit(y).transform(y).T)
    u = np.ascontiguousarray(Scaler.fit(uin).transform(uin).T)
    return x, u, windows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=None, help="default 2000 (--quick: 600)")
    ap.add_argument("--rounds", type=int, default=3, help="at least 3 (default)")
    ap.add_argument("--load", type=int, default=2, help="busy processes in the loaded phase")
    ap.add_argument("--quick", action="store_true", help="600 windows (a few minutes)")
    args = ap.parse_args()
    rounds = args.rounds
    if rounds < 3 or args.load < 1:
        sys.exit(f"--rounds must be >= 3 and --load >= 1, got {rounds} and {args.load}.")
    print_header(None)
    data = _data(args.windows or (600 if args.quick else 2000))
    print(f"{data[2]} windows per identify; {rounds} rounds; up to {_CALLS} calls per cell")
    results = {
        "idle (no load added)": _phase("idle", 0, rounds, data),
        f"loaded ({args.load} busy processes)": _phase("loaded", args.load, rounds, data),
    }
    _table(results)
    print_footer()


if __name__ == "__main__":
    main()
