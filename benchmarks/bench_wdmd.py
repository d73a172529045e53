"""Time the fast W-DMD against per-window refits on the same data, in one process.

Data: sample S5 (DLC2) from the built-in simulator, the 16 noisy measured states and the 2
inputs z-scored as method.md §1; windows of L = 100 snapshots, step 1, 3900 consecutive windows
(the paper's 100 s at 40 Hz), rank 6 (the paper's). References: a loop of ``pydmd.DMDc``
refits (Proctor form, full-state A = U^ A~ U^*, B; PyDMD's fit also computes eigenvalues, modes
and amplitudes, which ours does not) and a loop of ``numpy.linalg.lstsq`` refits (projected
least squares, the same quantities as ours). Before timing, A and B of a sample of windows are
checked to agree between the three. Imports and data are outside every timed region; each
contender runs once untimed, then ``--repeat`` interleaved rounds. Prints microseconds per
window (median and min-max over the rounds) and the speed-ups as ratios of medians. The W-DMD
holds BLAS at one thread while it solves (``windowed.BLAS_THREADS``); ``--threads`` limits the
references too. ``--breakdown`` adds where the one-worker W-DMD spends its time (cProfile; the
profiler's own overhead inflates the total a little).

    python benchmarks/bench_wdmd.py [--windows 3900] [--rank 6] [--workers N] [--repeat 7]
                                    [--threads N] [--quick] [--breakdown]
"""

from __future__ import annotations

import argparse
import cProfile
import pstats

import numpy as np
from _harness import (
    Timing,
    add_common_args,
    interleave,
    limit_threads,
    print_footer,
    print_header,
    ratio,
    rounds,
)
from pydmd import DMDc

from workbench.data import Scaler, input_matrix, load_sample, state_matrix
from workbench.models import windowed
from workbench.models.windowed import WindowConfig, WindowedDMDc

_AGREE = 1e-8  # relative agreement of A and B between the three implementations
_ROUNDS = {"repeat": 7, "quick_repeat": 5}  # timed rounds: default, --quick


def _pydmd_window(x, u, e, length, rank):
    s = e - length + 1
    d = DMDc(svd_rank=rank, svd_rank_omega=-1)
    d.fit(x[:, s : e + 1], u[:, s:e])
    basis = d.basis
    return basis @ d.operator.as_numpy_array @ basis.T.conj(), d.B


def _lstsq_window(x, u, e, length, rank):
    n = x.shape[0]
    s = e - length + 1
    om = np.vstack([x[:, s:e], u[:, s:e]])
    xp = x[:, s + 1 : e + 1]
    theta = np.linalg.lstsq(om.T, xp.T, rcond=None)[0].T
    uh = np.linalg.svd(xp, full_matrices=False)[0][:, :rank]
    p = uh @ uh.T
    return p @ theta[:, :n] @ p, p @ theta[:, n:]


def _pydmd_loop(x, u, ends, length, rank) -> None:
    for e in ends:
        _pydmd_window(x, u, e, length, rank)


def _lstsq_loop(x, u, ends, length, rank) -> None:
    for e in ends:
        _lstsq_window(x, u, e, length, rank)


def _check_agreement(w, x, u, ends, length, rank) -> None:
    """Same A and B from ours, PyDMD and lstsq on every 97th window (equal work)."""
    sample = ends[::97]
    ours = w.identify(sample)
    worst = 0.0
    for i, e in enumerate(sample):
        for ref in (_pydmd_window, _lstsq_window):
            a, b = ref(x, u, e, length, rank)
            for got, want in ((ours.A[i], a), (ours.B[i], b)):
                worst = max(worst, np.abs(got - want).max() / np.abs(want).max())
    if not worst <= _AGREE:
        raise AssertionError(f"W-DMD and the references differ by {worst:.1e} (> {_AGREE}).")
    print(f"check: A, B of {sample.size} windows agree with PyDMD and lstsq to {worst:.1e}")


# (label, function name, own time only?) of the W-DMD's stages, as cProfile names them
_STAGES = (
    ("eigh of X' X'^T (basis U^)", "eigh", False),
    ("semi-normal solve: Cholesky", "cholesky", False),
    ("semi-normal solve: triangular inverse", "_lower_inverse", False),
    ("semi-normal solve: the rest", "_theta_csne", True),
    ("Gram matrix, projections (matmul)", "identify_windows", True),
    ("chunks: gathering results", "run", True),
    ("identify: windows, inputs, assembly", "identify", True),
)


def _breakdown(w, ends, rounds: int = 3) -> None:
    """Microseconds per window of each stage of ``w.identify(ends)`` (cProfile, ``rounds`` runs)."""
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(rounds):
        w.identify(ends)
    prof.disable()
    stats = pstats.Stats(prof).stats  # {(file, line, name): (cc, nc, own, cumulative, callers)}
    per = 1e6 / (rounds * ends.size)
    total = sum(v[2] for v in stats.values()) * per
    print(f"where the 1-worker W-DMD spends its time (cProfile, {rounds} calls), us per window:")
    for label, name, own in _STAGES:
        sec = sum(v[2] if own else v[3] for k, v in stats.items() if k[2] == name)
        print(f"  {label:40s} {sec * per:6.1f}")
    print(f"  {'total (all functions)':40s} {total:6.1f}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--windows", type=int, default=None, help="default 3900 (--quick: 1500)")
    ap.add_argument("--rank", type=int, default=6)
    ap.add_argument("--length", type=int, default=100)
    ap.add_argument("--workers", type=int, default=None)
    ap.add_argument("--breakdown", action="store_true", help="profile the 1-worker W-DMD too")
    add_common_args(ap, **_ROUNDS)
    args = ap.parse_args()
    repeat = rounds(args, **_ROUNDS)
    windows = args.windows or (1500 if args.quick else 3900)
    with limit_threads(args.threads):
        print_header(args.threads)
        ds = load_sample("S5", history_s=windows / 40 + 10)
        y = state_matrix(ds, "measurement")
        uin = input_matrix(ds)
        x = Scaler.fit(y).transform(y).T
        u = Scaler.fit(uin).transform(uin).T
        cfg = WindowConfig(window=args.length, rank=args.rank, method="proctor")
        w = WindowedDMDc(x, u, cfg, 0.025, workers=args.workers)
        w1 = WindowedDMDc(x, u, cfg, 0.025, workers=1)
        ends = w.ends()[:windows]
        k = ends.size
        print(f"{k} windows, L = {args.length}, rank {args.rank}, 16 states, 2 inputs")
        held = windowed.BLAS_THREADS
        print(f"the W-DMD holds BLAS at {held} thread(s) while it solves (windowed.BLAS_THREADS)")
        _check_agreement(w, x, u, ends, args.length, args.rank)
        fast = f"fast W-DMD, {w.workers} workers"
        fast1 = "fast W-DMD, 1 worker"
        pyd, lsq = "PyDMD DMDc refit loop", "numpy lstsq refit loop"
        length, rank = args.length, args.rank
        seconds = interleave(
            {
                fast: lambda: w.identify(ends),
                pyd: lambda: _pydmd_loop(x, u, ends, length, rank),
                fast1: lambda: w1.identify(ends),
                lsq: lambda: _lstsq_loop(x, u, ends, length, rank),
            },
            repeat,
        )
        t = {name: Timing.of(s, 1e6 / k) for name, s in seconds.items()}
        print(
            f"us per window, {repeat} interleaved rounds after one warm-up run each "
            "(workers: the W-DMD's own thread pool, on top of the BLAS threads):"
        )
        for name, timing in t.items():
            print(f"  {name:24s} {timing.show()}")
        print("speed-up (ratio of medians):")
        for ref, short in ((pyd, "PyDMD"), (lsq, "lstsq")):
            for ours in (fast, fast1):
                print(f"  {short} / {ours:22s} {ratio(t[ref], t[ours])}")
        if args.breakdown:
            _breakdown(w1, ends)
    print_footer()


if __name__ == "__main__":
    main()
