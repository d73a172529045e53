"""Time the built-in simulator: one 1800 s load case at 40 Hz on one core, and the whole matrix.

Prints wall time and the real-time factor (simulated seconds per wall-clock second). The
mooring table and model assembly are built once beforehand (they are cached in normal use).

    python benchmarks/bench_simulator.py            # DLC2, three repeats
    python benchmarks/bench_simulator.py --matrix   # all eight DLCs once
"""

from __future__ import annotations

import argparse
import os
import platform
import time

from workbench.data import dlc_names, get_case
from workbench.data.simulate import SimulatorParams
from workbench.data.sources import _model


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dlc", default="DLC2")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--matrix", action="store_true", help="time all eight DLCs once")
    args = ap.parse_args()
    t0 = time.perf_counter()
    model = _model(SimulatorParams())
    print(
        f"machine: {platform.processor() or platform.machine()}, {os.cpu_count()} cores, "
        f"Python {platform.python_version()}"
    )
    print(f"model assembly (mooring table from cache or MoorPy): {time.perf_counter() - t0:.2f} s")
    cases = [get_case(d) for d in dlc_names()] if args.matrix else [get_case(args.dlc)]
    total = 0.0
    for case in cases:
        times = []
        for _ in range(1 if args.matrix else args.repeat):
            t = time.perf_counter()
            model.simulate(case)
            times.append(time.perf_counter() - t)
        best = min(times)
        total += best
        print(
            f"{case.dlc}: {case.duration:.0f} s simulated in {best:.2f} s "
            f"(real-time factor {case.duration / best:.0f}x)"
        )
    if args.matrix:
        print(f"whole matrix ({len(cases)} records): {total:.1f} s")


if __name__ == "__main__":
    main()
