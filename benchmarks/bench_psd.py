"""Time ``project_psd`` (the ASTKF's eigenvalue floor) against its earlier form, in one process.

The matrices are the ones the engine projects: every stack ``FilterBank`` hands to
``project_psd`` in a run of ``--steps`` steps of the four variants side by side (kf, stf,
sage_husa, astkf; 16 states, 16 measurements, 2 inputs, the random stable model of
``bench_filter.py``), recorded once: the Q estimates (these presets do not adapt R). Before
timing, the current function and the earlier one (commit ebd088d, copied below) are checked
to give bit-for-bit the same matrices and masks on every recorded stack. Prints how many
matrices and stacks need the eigendecomposition (a matrix does exactly when it has an
eigenvalue below the floor eps tr(M)/n), per variant (the engine projects every run's
candidate, also those of kf and stf, which keep their Q), then microseconds per call of each
form over the whole recording and over its positive definite stacks only (median and min-max
over ``--repeat`` interleaved rounds after one untimed warm-up) and the ratio of medians.

    python benchmarks/bench_psd.py [--steps 2000] [--repeat 7] [--threads N] [--quick]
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
    ratio,
    rounds,
)
from scipy.linalg.lapack import dpotrf

from workbench.filters import PRESETS, astkf, engine, run_filters
from workbench.models.source import FixedModel

_ROUNDS = {"repeat": 7, "quick_repeat": 5}  # timed rounds: default, --quick
_VARIANTS = ("kf", "stf", "sage_husa", "astkf")


def _earlier_project_psd(m, eps):
    """``project_psd`` as it was (commit ebd088d): the reference of the timing."""
    m = 0.5 * (m + m.transpose(0, 2, 1))
    n = m.shape[1]
    floor = np.maximum(eps * np.einsum("kii->k", m) / n, eps * 1e-12)
    shifted = m.copy()
    np.einsum("kii->ki", shifted)[...] -= floor[:, None]
    bad = ~np.array([dpotrf(mi, lower=1, clean=0, overwrite_a=0)[1] == 0 for mi in shifted])
    if bad.any():
        lb, vb = np.linalg.eigh(m[bad])
        lb = np.maximum(lb, floor[bad][:, None])
        mb = (vb * lb[:, None, :]) @ vb.transpose(0, 2, 1)
        m[bad] = 0.5 * (mb + mb.transpose(0, 2, 1))
    return m, bad


def _system(n=16, m=2, steps=2000, seed=0):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = 0.97 * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    x = np.zeros((steps, n))
    u = rng.standard_normal((steps, m))
    for k in range(1, steps):
        x[k] = a @ x[k - 1] + b @ u[k - 1] + 0.1 * rng.standard_normal(n)
    y = x + np.sqrt(0.2) * rng.standard_normal(x.shape)
    return a, b, y, u


def _recorded(steps: int) -> list[tuple[np.ndarray, np.ndarray]]:
    """Every (stack, eps) the engine projects in one run of the four variants side by side."""
    a, b, y, u = _system(steps=steps)
    n, bsz = a.shape[0], len(_VARIANTS)
    calls = []

    def spy(m, eps):
        calls.append((m.copy(), np.array(eps, float, copy=True)))
        return astkf.project_psd(m, eps)

    real = engine.project_psd
    engine.project_psd = spy
    try:
        run_filters(
            y=np.repeat(y[None], bsz, 0),
            u=np.repeat(u[None], bsz, 0),
            h=np.eye(n),
            settings=[PRESETS[v] for v in _VARIANTS],
            models=FixedModel(a, b),
            x0=np.zeros((bsz, n)),
            p0=np.repeat(np.eye(n)[None], bsz, 0),
            q0=np.repeat(0.01 * np.eye(n)[None], bsz, 0),
            r0=np.repeat(0.2 * np.eye(n)[None], bsz, 0),
            start=1,
            dt=0.025,
        )
    finally:
        engine.project_psd = real
    return calls


def _check_identical(calls) -> None:
    for i, (m, eps) in enumerate(calls):
        new, new_bad = astkf.project_psd(m, eps)
        old, old_bad = _earlier_project_psd(m, eps)
        if not (np.array_equal(new_bad, old_bad) and np.array_equal(new, old)):
            raise AssertionError(f"project_psd and its earlier form differ on stack {i}.")
    print(f"check: both forms give bit-for-bit the same matrices and masks on {len(calls)} stacks")


def _loop(fn, calls):
    return lambda: [fn(m, eps) for m, eps in calls]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--steps", type=int, default=None, help="default 2000 (--quick: 500)")
    add_common_args(ap, **_ROUNDS)
    args = ap.parse_args()
    repeat = rounds(args, **_ROUNDS)
    steps = args.steps or (500 if args.quick else 2000)
    with limit_threads(args.threads):
        print_header(args.threads)
        calls = _recorded(steps)
        _check_identical(calls)
        masks = [astkf.project_psd(m, eps)[1] for m, eps in calls]
        n_mat = sum(k.size for k in masks)
        n_eigh = sum(int(k.sum()) for k in masks)
        pd_calls = [c for c, k in zip(calls, masks, strict=True) if not k.any()]
        print(
            f"{len(calls)} stacks of {calls[0][0].shape[0]} {calls[0][0].shape[1]}x"
            f"{calls[0][0].shape[1]} matrices ({', '.join(_VARIANTS)}; Q); "
            f"{n_eigh} of {n_mat} matrices ({100 * n_eigh / n_mat:.0f} %) in "
            f"{len(calls) - len(pd_calls)} stacks have an eigenvalue below the floor"
        )
        per_variant = np.sum(masks, axis=0)
        print(
            "  below the floor, per variant: "
            + ", ".join(f"{v} {c}" for v, c in zip(_VARIANTS, per_variant, strict=True))
        )
        contenders = {
            "new": _loop(astkf.project_psd, calls),
            "old": _loop(_earlier_project_psd, calls),
        }
        if pd_calls:
            contenders["new_pd"] = _loop(astkf.project_psd, pd_calls)
            contenders["old_pd"] = _loop(_earlier_project_psd, pd_calls)
        seconds = interleave(contenders, repeat)
        per_call = {"new": len(calls), "old": len(calls), "new_pd": len(pd_calls)}
        per_call["old_pd"] = len(pd_calls)
        t = {k: Timing.of(s, 1e6 / per_call[k]) for k, s in seconds.items()}
        print(f"us per call, {repeat} interleaved rounds after one warm-up run each:")
        print(f"  all stacks, earlier form:  {t['old'].show()}")
        print(f"  all stacks, project_psd:   {t['new'].show()}  {ratio(t['old'], t['new'])} faster")
        if pd_calls:
            print(f"  PD stacks, earlier form:   {t['old_pd'].show()}")
            print(
                f"  PD stacks, project_psd:    {t['new_pd'].show()}  "
                f"{ratio(t['old_pd'], t['new_pd'])} faster"
            )
    print_footer()


if __name__ == "__main__":
    main()
