"""Shared harness of the benchmarks: machine header, BLAS thread limit, interleaved timing.

Every timed contender is a zero-argument callable whose whole call is timed; everything it
needs (imports, data, input arrays) is built before. :func:`interleave` runs each contender
once untimed (warm-up), then ``repeat`` rounds of all contenders in turn (ours, reference, ours,
reference, ...), so that a slow phase of the machine hits every contender alike.

Run the scripts as ``python benchmarks/<script>.py`` (this module is imported from the
script's folder).
"""

from __future__ import annotations

import argparse
import contextlib
import os
import platform
import resource
import statistics
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

try:
    import threadpoolctl
except ImportError:  # optional: without it, no BLAS thread count and no --threads
    threadpoolctl = None


def add_common_args(ap: argparse.ArgumentParser, repeat: int, quick_repeat: int) -> None:
    """Add ``--repeat``, ``--threads`` and ``--quick`` to a benchmark's parser."""
    ap.add_argument(
        "--repeat",
        type=int,
        default=None,
        help=f"timed rounds after the warm-up (at least 3; default {repeat}, --quick "
        f"{quick_repeat})",
    )
    ap.add_argument(
        "--threads",
        type=int,
        default=None,
        help="limit BLAS threads for the whole run (threadpoolctl; default: leave as is)",
    )
    ap.add_argument("--quick", action="store_true", help="a smaller run (about 15 s)")


def rounds(args: argparse.Namespace, repeat: int, quick_repeat: int) -> int:
    """The number of timed rounds; refuses fewer than three (a median and a spread need them)."""
    n = args.repeat if args.repeat is not None else quick_repeat if args.quick else repeat
    if n < 3:
        sys.exit(f"--repeat must be at least 3, got {n}.")
    return n


def limit_threads(threads: int | None) -> contextlib.AbstractContextManager:
    """A context that limits the BLAS thread pools to ``threads`` (None: no change)."""
    if threads is None:
        return contextlib.nullcontext()
    if threads < 1:
        sys.exit(f"--threads must be at least 1, got {threads}.")
    if threadpoolctl is None:
        sys.exit("--threads needs threadpoolctl (pip install threadpoolctl).")
    return threadpoolctl.threadpool_limits(limits=threads, user_api="blas")


def _blas_lines() -> list[str]:
    if threadpoolctl is None:
        blas = np.show_config(mode="dicts")["Build Dependencies"]["blas"]
        return [
            f"BLAS: {blas.get('name')} {blas.get('version')} "
            "(thread count unknown: threadpoolctl not installed)"
        ]
    lines = []
    for pool in threadpoolctl.threadpool_info():
        lib = os.path.join(*pool["filepath"].split(os.sep)[-2:])  # e.g. numpy.libs/libopenblas
        detail = ", ".join(
            str(pool[key])
            for key in ("version", "architecture", "threading_layer")
            if pool.get(key)
        )
        lines.append(
            f"{pool['user_api']}: {pool['internal_api']}"
            + (f" ({detail})" if detail else "")
            + f", {pool['num_threads']} threads, {lib}"
        )
    return lines or ["BLAS: no thread pool found by threadpoolctl"]


def print_header(threads: int | None) -> None:
    """Print machine, load, CPU count, numpy and BLAS (call inside :func:`limit_threads`)."""
    usable = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else "?"
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs "
        f"({usable} usable), Python {platform.python_version()}, numpy {np.__version__}"
    )
    for line in _blas_lines():
        print(line)
    print(f"BLAS threads: {'as found' if threads is None else f'limited to {threads}'}")
    print_load("at start")


def print_load(when: str) -> None:
    """Print the 1, 5 and 15 minute load averages."""
    one, five, fifteen = os.getloadavg()
    print(f"load average {when} (1/5/15 min): {one:.2f} {five:.2f} {fifteen:.2f}")


def print_footer() -> None:
    """Print the load and this process's peak resident memory."""
    print_load("at end")
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss  # KiB on Linux, bytes on macOS
    mib = rss / 2**20 if sys.platform == "darwin" else rss / 2**10
    print(f"peak memory (ru_maxrss): {mib:.0f} MiB")


def interleave(contenders: dict[str, Callable[[], object]], repeat: int) -> dict[str, list]:
    """Warm up each contender once, then time ``repeat`` interleaved rounds; seconds per call."""
    for fn in contenders.values():
        fn()
    times: dict[str, list[float]] = {name: [] for name in contenders}
    for _ in range(repeat):
        for name, fn in contenders.items():
            t = time.perf_counter()
            fn()
            times[name].append(time.perf_counter() - t)
    return times


@dataclass(frozen=True)
class Timing:
    """Per-round values of one contender (any unit)."""

    values: tuple[float, ...]

    @classmethod
    def of(cls, seconds: list[float], scale: float = 1.0) -> Timing:
        """Seconds per round times ``scale`` (e.g. 1e6 / steps for microseconds per step)."""
        return cls(tuple(s * scale for s in seconds))

    @property
    def median(self) -> float:
        return statistics.median(self.values)

    def show(self, digits: int = 1, width: int = 7) -> str:
        """``median M (min-max A-B)``."""
        lo, hi = min(self.values), max(self.values)
        return f"median {self.median:{width}.{digits}f} (min-max {lo:.{digits}f}-{hi:.{digits}f})"


def ratio(num: Timing, den: Timing) -> str:
    """Ratio of medians, with the range of the per-round ratios (rounds are interleaved)."""
    per_round = [a / b for a, b in zip(num.values, den.values, strict=True)]
    return f"{num.median / den.median:.2f}x (per-round {min(per_round):.2f}-{max(per_round):.2f})"
