"""``python -m workbench.data``: generate the matrix, print statistics and natural periods.

Commands::

    python -m workbench.data generate [--dlc DLC1 ...]   # simulate (or load) records, with progress
    python -m workbench.data stats [--openfast-dir DIR]  # DLC1/DLC2 vs paper Table 2 and OpenFAST
    python -m workbench.data periods                     # natural periods vs their targets
"""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from workbench.cli import console, exit_on_user_error, find_shared_openfast
from workbench.data import OpenFASTSource, generate_records, get_case, load_record
from workbench.data.schema import DISPLACEMENTS
from workbench.data.simulate.params import NATURAL_PERIOD_TARGETS as PERIOD_TARGETS
from workbench.errors import StorageError
from workbench.reference import paper


def _stats(ds, t_min: float) -> dict[str, tuple[float, float]]:
    sel = ds.sel(time=slice(t_min, None))
    return {c: (float(sel[c].mean()), float(sel[c].std())) for c in DISPLACEMENTS}


def _ratio(a: float, b: float) -> str:
    return f"{a / b:6.2f}" if b != 0 else "   n/a"


def cmd_stats(args: argparse.Namespace, con: Console) -> int:
    """Print DLC1/DLC2 statistics beside the paper's Table 2 and the OpenFAST runs."""
    ref = paper()["table2"]
    of_dir = Path(args.openfast_dir) if args.openfast_dir else find_shared_openfast()
    for dlc in args.dlc:
        ours = load_record(dlc)
        full = _stats(ours, 0.0)
        t = Table(
            title=f"{dlc}: built-in simulator vs the paper's Table 2 (0-1800 s, incl. start-up)"
        )
        for col in ("channel", "unit", "paper mean", "ours", "ratio", "paper std", "ours", "ratio"):
            t.add_column(col, justify="right" if col not in ("channel", "unit") else "left")
        for i, c in enumerate(ref["channels"]):
            pm, ps = ref[dlc]["mean"][i], ref[dlc]["std"][i]
            om, os_ = full[c]
            t.add_row(
                c,
                ours[c].attrs["units"],
                f"{pm:.4g}",
                f"{om:.4g}",
                _ratio(om, pm),
                f"{ps:.4g}",
                f"{os_:.4g}",
                _ratio(os_, ps),
            )
        con.print(t)
        if of_dir is None:
            con.print(
                "[yellow]OpenFAST reference runs not found (set --openfast-dir or "
                "WORKBENCH_OPENFAST_DIR); skipping that comparison.[/yellow]"
            )
            continue
        of = OpenFASTSource(of_dir).record(get_case(dlc))
        a, b = _stats(of, 200.0), _stats(ours, 200.0)
        t = Table(title=f"{dlc}: built-in simulator vs OpenFAST v5 ({of_dir.name}), t > 200 s")
        for col in (
            "channel",
            "unit",
            "OpenFAST mean",
            "ours",
            "ratio",
            "OpenFAST std",
            "ours",
            "ratio",
        ):
            t.add_column(col, justify="right" if col not in ("channel", "unit") else "left")
        for c in DISPLACEMENTS:
            t.add_row(
                c,
                ours[c].attrs["units"],
                f"{a[c][0]:.4g}",
                f"{b[c][0]:.4g}",
                _ratio(b[c][0], a[c][0]),
                f"{a[c][1]:.4g}",
                f"{b[c][1]:.4g}",
                _ratio(b[c][1], a[c][1]),
            )
        con.print(t)
    con.print(
        "Ratios are ours / reference. The paper's heave mean is positive where OpenFAST's is "
        "negative (sign convention or absolute values); its Table 2 spans 0-1800 s and so "
        "includes the start-up transient. See README 'Simulator vs OpenFAST'."
    )
    return 0


def cmd_periods(args: argparse.Namespace, con: Console) -> int:  # noqa: ARG001
    """Print the natural periods of the parked linearisation beside their targets."""
    from workbench.data.simulate import SimulatorParams
    from workbench.data.sources import simulator_model

    modes = simulator_model(SimulatorParams()).natural_modes()
    t = Table(title="Natural periods of the built-in simulator (parked linearisation)")
    for col in ("DOF", "period (s)", "frequency (Hz)", "damping ratio", "target (s)", "ok"):
        t.add_column(col, justify="right" if col != "DOF" else "left")
    for m in modes:
        lo, hi = PERIOD_TARGETS[m["dof"]]
        ok = lo <= m["period"] <= hi
        t.add_row(
            m["dof"],
            f"{m['period']:.2f}",
            f"{m['frequency_hz']:.4f}",
            f"{m['damping_ratio']:.4f}",
            f"{lo:.1f}-{hi:.1f}",
            "yes" if ok else "[red]no[/red]",
        )
    con.print(t)
    return 0


def cmd_generate(args: argparse.Namespace, con: Console) -> int:
    """Simulate (or load from the cache) the requested records."""
    from workbench.data.cache import CacheNotWritten

    with warnings.catch_warnings():
        warnings.simplefilter("error", CacheNotWritten)  # filling the cache is the point here
        try:
            recs = generate_records(args.dlc or None)
        except CacheNotWritten as exc:
            raise StorageError(str(exc)) from None
    con.print(f"{len(recs)} record(s) ready in the cache.")
    return 0


@exit_on_user_error
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m workbench.data``."""
    ap = argparse.ArgumentParser(
        prog="python -m workbench.data", description=__doc__.split("\n")[0]
    )
    sub = ap.add_subparsers(dest="cmd", required=True)
    s = sub.add_parser("stats", help="DLC1/DLC2 statistics vs the paper's Table 2 and OpenFAST")
    s.add_argument("--dlc", nargs="+", default=["DLC1", "DLC2"], choices=["DLC1", "DLC2"])
    s.add_argument("--openfast-dir", help="folder with DLC1.outb, DLC2.outb (default: ../shared)")
    g = sub.add_parser("generate", help="simulate (or load from the cache) the DLC records")
    g.add_argument("--dlc", nargs="*", help="DLC names (default: all eight)")
    sub.add_parser("periods", help="natural periods of the simulator vs their targets")
    args = ap.parse_args(argv)
    con = console()
    return {"stats": cmd_stats, "generate": cmd_generate, "periods": cmd_periods}[args.cmd](
        args, con
    )


if __name__ == "__main__":
    np.set_printoptions(precision=4)
    sys.exit(main())
