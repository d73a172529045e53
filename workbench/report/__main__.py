"""``python -m workbench.report RESULTS... --out reports/NAME``: build a report from stored results.

Bad input (a path that does not exist, an unreadable file, results lacking a needed variable)
gives one sentence on stderr and exit code 2; ``WORKBENCH_DEBUG=1`` shows the traceback.
"""

from __future__ import annotations

import argparse
import os
import sys

from workbench.errors import WorkbenchError


def main(argv: list[str] | None = None) -> int:
    """Parse the command line and build the report.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default ``sys.argv[1:]``).

    Returns
    -------
    int
        0 on success, 2 on bad input.
    """
    ap = argparse.ArgumentParser(
        prog="python -m workbench.report",
        description=(
            "Build index.md and a self-contained index.html with PNG figures from stored "
            "results: sweep directories (results.nc, analysis.nc), results/analysis/trials "
            "netCDF files. Nothing is simulated or estimated."
        ),
        epilog=(
            "Example: python -m workbench +sweep=paper; python -m workbench.report "
            "experiments/sweeps/paper/<launch> experiments/studies/astkf_default/trials.nc "
            "--out reports/paper"
        ),
    )
    ap.add_argument("results", nargs="+", help="sweep directories or netCDF files")
    ap.add_argument("--out", required=True, help="output directory (replaced if it exists)")
    ap.add_argument("--title", default=None, help="report title")
    args = ap.parse_args(argv)
    from workbench.report.build import build_report

    try:
        path = build_report(
            args.results,
            args.out,
            title=args.title,
            progress=lambda m: print(m, file=sys.stderr),
        )
    except WorkbenchError as exc:
        if os.environ.get("WORKBENCH_DEBUG"):
            raise
        print(f"error: {exc}", file=sys.stderr)
        return 2
    print(path)
    return 0


if __name__ == "__main__":
    sys.exit(main())
