"""Time the scores of one experiment and the part the spectral and fatigue scores take.

Synthetic arrays of the paper's matrix: ``--samples`` (32) samples x ``--estimators`` (15)
estimators x ``--steps`` (1600: a 40 s segment) x 16 states. The truth is a wave-frequency
swell, a 0.6 Hz component and a little noise per channel; each estimate is the truth plus white
noise of its own level (0.05-0.5 of the signal: about half the steps are turning points, as in
the filters' estimates). Prints seconds per call of :func:`workbench.estimate.scores.score`
(everything, the spectral scores included) and of
:func:`~workbench.estimate.scores.spectral_scores` alone (what they add): median and min-max
over ``--repeat`` interleaved rounds after one untimed warm-up.

    python benchmarks/bench_scores.py [--samples 32] [--estimators 15] [--steps 1600]
                                      [--repeat 7] [--threads N] [--quick]
"""

from __future__ import annotations

import argparse

import numpy as np
from _harness import (
    Timing,
    add_common_args,
    interleave,
    limit_threads,
    print_footer,
    print_header,
    rounds,
)

from workbench.data import DT
from workbench.estimate.scores import score, spectral_scores

_ROUNDS = {"repeat": 7, "quick_repeat": 3}  # timed rounds: default, --quick


def _arrays(samples: int, estimators: int, steps: int, seed: int = 0):
    rng = np.random.default_rng(seed)
    t = np.arange(steps) * DT
    phase = rng.uniform(0, 2 * np.pi, (samples, 1, 16, 2))
    truth = np.sin(2 * np.pi * 0.1 * t[:, None] + phase[..., 0]) + 0.3 * np.sin(
        2 * np.pi * 0.6 * t[:, None] + phase[..., 1]
    )
    truth = truth + 0.02 * rng.normal(size=(samples, steps, 16))
    level = np.linspace(0.05, 0.5, estimators)[None, :, None, None]
    est = truth[:, None] + level * rng.normal(size=(samples, estimators, steps, 16))
    return est, truth


def main() -> None:
    """Parse the arguments, time the scores and print the table."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--samples", type=int, default=32)
    ap.add_argument("--estimators", type=int, default=15)
    ap.add_argument("--steps", type=int, default=1600)
    add_common_args(ap, **_ROUNDS)
    args = ap.parse_args()
    if args.quick:
        args.samples = min(args.samples, 8)
    repeat = rounds(args, **_ROUNDS)
    with limit_threads(args.threads):
        print_header(args.threads)
        est, truth = _arrays(args.samples, args.estimators, args.steps)
        std, measured = np.ones((args.samples, 16)), np.ones(16, bool)
        methods = ["measure", *[f"e{i}" for i in range(1, args.estimators)]]
        ids = [f"S{i + 1}" for i in range(args.samples)]
        times = interleave(
            {
                "score (all)": lambda: score(est, truth, std, measured, methods, ids),
                "spectral_scores": lambda: spectral_scores(est, truth, measured),
            },
            repeat,
        )
        print(f"{args.samples} samples x {args.estimators} estimators x {args.steps} steps x 16")
        for name, sec in times.items():
            print(f"{name:>16}: {Timing.of(sec).show(3)} s")
        print_footer()


if __name__ == "__main__":
    main()
