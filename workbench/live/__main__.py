"""``python -m workbench.live``: replay a record through the streaming estimator.

Streams a stretch of one sample's record (built-in simulator or OpenFAST files) sample by
sample through :class:`~workbench.live.Estimator`, as fast as it goes or paced at the record's
40 Hz (``--realtime``), with a live view of the running errors, the filter's statistics and
the per-step latency; ``--out`` writes the batch path's result file of the same settings.
See docs/live.md.

An argparse tool rather than a Hydra app: a handful of flags, one run at a time, an
interactive view, and no run folders; every setting it does not expose is the batch path's
default. Bad input is one sentence on stderr and exit code 2; Ctrl-C prints the summary so
far, writes nothing and exits with 130.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
from pathlib import Path

from workbench.cli import INTERRUPTED, edge_failure, hold_blas_threads
from workbench.errors import ConfigError

#: What an interrupted replay says (it never writes a partial result).
INTERRUPTED_LIVE = "interrupted: nothing was written (a result file holds a whole replay)."


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one sentence and exit code 2."""

    def error(self, message: str):
        """Print ``error: <message>`` and exit with 2.

        Parameters
        ----------
        message : str
            What argparse found wrong.
        """
        self.exit(2, f"error: {message} (see --help).\n")


def parser() -> argparse.ArgumentParser:
    """The command-line options.

    Returns
    -------
    argparse.ArgumentParser
    """
    from workbench.filters.settings import PRESETS
    from workbench.models.source import POLICIES

    ap = _Parser(
        prog="python -m workbench.live",
        description="Replay a record through the streaming W-DMD + Kalman estimator, sample "
        "by sample, with a live view of the running errors, the filter and the per-step "
        "latency.",
        epilog="Example: python -m workbench.live --sample S5 --realtime --out s5.nc",
    )
    src = ap.add_argument_group("data")
    src.add_argument("--sample", default="S5", help="sample id S1..S32 (default S5)")
    src.add_argument(
        "--openfast",
        metavar="DIR",
        help="folder of OpenFAST output files (DLC1.outb, ...); default: the built-in simulator",
    )
    src.add_argument(
        "--t0",
        type=float,
        metavar="S",
        help="start of the replayed stretch, s of record time (default: 20 s before the "
        "sample's analysis segment, as the batch path)",
    )
    src.add_argument(
        "--t1",
        type=float,
        metavar="S",
        help="end of the stretch, s (default: the end of the analysis segment)",
    )
    est = ap.add_argument_group("estimator")
    est.add_argument("--rank", type=int, default=6, help="W-DMD rank, 1..16 (default 6)")
    est.add_argument("--window", type=int, default=100, help="window length L (default 100)")
    est.add_argument(
        "--refresh", default="every", choices=POLICIES, help="model refresh policy (default every)"
    )
    est.add_argument(
        "--filter", default="astkf", choices=list(PRESETS), help="filter variant (default astkf)"
    )
    run = ap.add_argument_group("run")
    run.add_argument(
        "--realtime",
        action="store_true",
        help="pace the samples at the record's 40 Hz (sleep to the wall clock; overruns are "
        "reported)",
    )
    run.add_argument(
        "--out",
        metavar="PATH",
        help="write the batch path's result file (netCDF, atomic) of the same settings",
    )
    run.add_argument(
        "--quiet",
        action="store_true",
        help="plain progress lines every 5 s of record time instead of the live view "
        "(also when the output is not a terminal)",
    )
    return ap


def _settings(args: argparse.Namespace):
    """Window, filter and data source of the options (checked before any data is loaded)."""
    from workbench.data import STATES, BuiltinSource, OpenFASTSource
    from workbench.filters.settings import preset
    from workbench.models.windowed import WindowConfig

    if not (1 <= args.rank <= len(STATES)):
        raise ConfigError(
            f"--rank must be between 1 and {len(STATES)} (the number of states), got {args.rank}."
        )
    if args.out and Path(args.out).is_dir():
        raise ConfigError(f"--out {args.out!r} is a folder; expected a file name (e.g. s5.nc).")
    window = WindowConfig(window=args.window, rank=args.rank, refresh=args.refresh)
    source = OpenFASTSource(args.openfast) if args.openfast else BuiltinSource()
    return window, preset(args.filter), source


def _title(args: argparse.Namespace, window) -> str:
    from workbench.data import get_sample

    src = f"OpenFAST {args.openfast}" if args.openfast else "built-in simulator"
    smp = get_sample(args.sample)
    return (
        f"{smp.sample} ({smp.dlc}), {src}: W-DMD rank {window.rank}, L = {window.window}, "
        f"refresh {window.refresh}, {args.filter}{', realtime' if args.realtime else ''}"
    )


def _view(args: argparse.Namespace, title: str):
    from workbench.live.view import LiveView, PlainView

    if args.quiet or not sys.stdout.isatty():
        return PlainView(title)
    return LiveView(title)


def _write(path: Path, rec, est, stats, args: argparse.Namespace) -> None:
    """The batch path's result, labelled as a live replay, written atomically."""
    from workbench.data import DT
    from workbench.fsio import write_netcdf_atomic
    from workbench.results import encoding_for

    ds = rec.dataset(est)
    p50, p99, top = stats.latency_ms([50, 99, 100])
    replay_attrs = {
        "t0_s": float(stats.stretch.time[0]),
        "t1_s": float(stats.stretch.time[-1] + DT),
        "realtime": bool(args.realtime),
        "overruns": int(stats.overruns),
        "step_latency_ms": {"p50": float(p50), "p99": float(p99), "max": float(top)},
        "load_average_1min": float(stats.load()),
    }
    ds.attrs.update(
        {
            "produced_by": "python -m workbench.live (a replay through the streaming Estimator)",
            "live_replay": json.dumps(replay_attrs),
        }
    )
    write_netcdf_atomic(ds, path, encoding=encoding_for(ds))


def run(args: argparse.Namespace) -> int:
    """Replay, show, summarise and (``--out``) write.

    Parameters
    ----------
    args : argparse.Namespace
        The parsed options (:func:`parser`).

    Returns
    -------
    int
        0 when done, 130 when interrupted (nothing written).
    """
    from workbench.live.replay import ResultRecorder, estimator_for, load_stretch, replay
    from workbench.live.view import PlainView, summary

    window, settings, source = _settings(args)
    title = _title(args, window)
    stretch = load_stretch(
        args.sample,
        window,
        settings,
        t0=args.t0,
        t1=args.t1,
        source=source,
        batch_only=bool(args.out),
    )
    est = estimator_for(stretch, window, settings)
    rec = ResultRecorder(stretch) if args.out else None
    with _view(args, title) as view:
        stats = replay(stretch, est, realtime=args.realtime, view=view, recorder=rec)
        view(stats, force=True)
    print(summary(stats, None if isinstance(view, PlainView) else title), flush=True)
    if stats.interrupted:
        print(INTERRUPTED_LIVE, file=sys.stderr)
        return INTERRUPTED
    if args.out:
        _write(Path(args.out), rec, est, stats, args)
        print(f"wrote {args.out}")
    return 0


def main(argv: list[str] | None = None) -> int:
    """The entry point: parse, run, turn bad input into one sentence and exit code 2.

    Parameters
    ----------
    argv : list of str, optional
        Arguments (default: the command line).

    Returns
    -------
    int
        The exit code (0, 2 on bad input, 130 on Ctrl-C).
    """
    try:
        args = parser().parse_args(argv)
        hold_blas_threads()
        return run(args)
    except SystemExit as exc:  # argparse: --help (0) or a bad option (2, message printed)
        return exc.code if isinstance(exc.code, int) else 2
    except KeyboardInterrupt:
        print(INTERRUPTED_LIVE, file=sys.stderr)
        return INTERRUPTED
    except Exception as exc:
        failure = edge_failure(exc)
        if failure is None or os.environ.get("WORKBENCH_DEBUG"):
            raise
        print(failure[1], file=sys.stderr)
        return failure[0]


if __name__ == "__main__":
    raise SystemExit(main())
