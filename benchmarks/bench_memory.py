"""Peak memory and wall time of whole jobs, each in a fresh process, against their targets.

Every scenario runs ``python -m workbench ...`` (or, for ``collect``, the combining step of a
multirun) in its own child process; the peak resident memory is the child's ``ru_maxrss``
(``os.wait4``: the largest RSS the child, or a process it waited for, ever had), the time is
the child's wall time including interpreter start-up and imports. The machine's load average
is printed before and after each scenario: other work on the machine slows the jobs down (it
does not change their memory).

Scenarios (``--scenario``; default: all):

``matrix``
    The 32-sample DLC matrix, default settings, built-in data: ``case=matrix``.
``matrix_iv``
    The same with ``model=iv_kinematic`` (L = 24000: 630 s of history per sample).
``matrix_openfast``
    The same on the OpenFAST runs: ``data=openfast data.dir=<dir> case=matrix`` (skipped
    with a message when the folder is absent; ``--openfast-dir`` or
    ``$WORKBENCH_OPENFAST_DIR`` name it).
``segment600``
    One 600 s filtered record: sample S5 with ``case.history_s=560`` (560 s of history plus
    the 40 s analysis segment; the filters run over the whole 600 s, the metrics cover the
    segment, as for every sample).
``collect``
    Combining a 4-setting sweep of matrix jobs (e.g. ``+sweep=rank case=matrix``) into
    ``results.nc`` (:func:`workbench.results.collect`); the job files are copies of the
    ``matrix`` job's ``result.nc`` with a swept ``model.rank`` (made beforehand, not
    measured). No target of the brief; shown for the multirun's last step.

Jobs write their files (``save=true``, ``resume=false``) into a temporary
``WORKBENCH_EXPERIMENTS_DIR`` that is removed at the end. The record cache is filled first in
a separate, unmeasured process, so no scenario pays for simulating records. ``--quick`` runs
the matrix scenarios on the four samples of DLC2 instead of 32 (the targets are for 32 and are
then not judged).

    python benchmarks/bench_memory.py [--quick] [--scenario matrix segment600 ...]
                                      [--openfast-dir DIR] [--keep]
"""

from __future__ import annotations

import argparse
import os
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from pathlib import Path

from _harness import print_load

from workbench.cli import find_shared_openfast

GB = 1e9  # targets are in decimal gigabytes (1 GB = 10^9 bytes = 953.7 MiB)
MiB = 2**20


@dataclass(frozen=True)
class Scenario:
    """One measured child process."""

    name: str
    what: str
    overrides: tuple[str, ...]
    target_gb: float | None
    matrix: bool = True  # --quick runs it on four samples


SCENARIOS = {
    s.name: s
    for s in (
        Scenario("matrix", "32-sample matrix, default, built-in", ("case=matrix",), 1.0),
        Scenario(
            "matrix_iv",
            "32-sample matrix, model=iv_kinematic",
            ("case=matrix", "model=iv_kinematic"),
            1.5,
        ),
        Scenario(
            "matrix_openfast",
            "32-sample matrix, default, OpenFAST",
            ("data=openfast", "data.dir={openfast}", "case=matrix"),
            1.0,
        ),
        Scenario(
            "segment600",
            "one 600 s record (S5, 560 s history)",
            ("case.samples=S5", "case.history_s=560"),
            0.5,
            matrix=False,
        ),
        Scenario("collect", "collect 4 matrix jobs (results.nc)", (), None, matrix=False),
    )
}


@dataclass
class Measured:
    """What a child process used."""

    peak_bytes: int
    wall_s: float
    returncode: int
    tail: str


def run_child(cmd: list[str], env: dict[str, str], log: Path) -> Measured:
    """Run ``cmd`` to its end; its peak RSS (``ru_maxrss`` from ``wait4``) and wall time."""
    t0 = time.perf_counter()
    with log.open("w") as out:
        proc = subprocess.Popen(cmd, env=env, stdout=out, stderr=subprocess.STDOUT)
        _, status, usage = os.wait4(proc.pid, 0)
    wall = time.perf_counter() - t0
    proc.returncode = os.waitstatus_to_exitcode(status)  # reaped here, not by Popen
    scale = 1 if sys.platform == "darwin" else 1024  # ru_maxrss: KiB on Linux, bytes on macOS
    lines = log.read_text(errors="replace").splitlines()
    return Measured(usage.ru_maxrss * scale, wall, proc.returncode, "\n".join(lines[-15:]))


def job_command(
    overrides: tuple[str, ...], quick: bool, matrix: bool, phases: bool = False
) -> list[str]:
    """``python -m workbench`` with the scenario's overrides (and the quick sample set)."""
    args = list(overrides)
    if quick and matrix:
        args.append("case.samples=DLC2")
    head = [sys.executable, __file__, _CHILD] if phases else [sys.executable, "-m", "workbench"]
    return [*head, *args, "save=true", "resume=false"]


_MAKE_SWEEP = """
import sys
from pathlib import Path
import xarray as xr
from workbench import results as R
src, root = Path(sys.argv[1]), Path(sys.argv[2])
base = R.strip_swept(xr.load_dataset(src))
base.attrs = {k: v for k, v in base.attrs.items() if not k.startswith("provenance_")}
for i, rank in enumerate((3, 4, 6, 8)):
    swept = {"model_rank": rank}
    ds = R.add_swept_dims(base, swept)
    prov = R.provenance(
        config_yaml="", overrides=[f"model.rank={rank}"], swept=swept, job_hash=f"bench{i}",
        started=R.now_iso(), ended=R.now_iso(), status="ok", wall_s=0.0,
        settings={"case": "matrix", "rank": rank, "job": "estimate"}, summary=R.summarize(ds),
        served_from="bench_memory (a copy)",  # a copy: kept out of the job store
    )
    d = root / f"{i}_model.rank={rank}"
    d.mkdir(parents=True)
    R.save_job(ds, prov, d)
"""

_COLLECT = (
    "import sys; from pathlib import Path; from workbench.results import collect; "
    "print(collect(Path(sys.argv[1]))[0])"
)

#: Functions timed and sampled by ``--phases`` (module, name); absent ones are left out.
PHASES = (
    ("workbench.data", "load_sample"),
    ("workbench.estimate.core", "prepare_batch"),
    ("workbench.estimate.core", "physics_column"),
    ("workbench.estimate.core", "run_filters"),
    ("workbench.estimate.core", "assemble"),
    ("workbench.estimate.core", "rts_smooth"),
    ("workbench.estimate.core", "score"),
    ("workbench.estimate.core", "to_dataset"),
    ("workbench.results.combining", "combine"),
    ("workbench.results.store", "write_netcdf_atomic"),
    ("workbench.results.combining", "write_netcdf_atomic"),
)
_CHILD = "--phase-child"
_MARK = "== phases"


def _rss_mib() -> float:
    with open("/proc/self/status") as fh:
        for line in fh:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return float("nan")


def phase_child(argv: list[str]) -> None:
    """Run a job (or ``collect <dir>``) with its RSS sampled every 5 ms per phase.

    The RSS is attributed to the innermost of the :data:`PHASES` running; at exit a table of
    calls, RSS on entry (first call), the peak while the phase was innermost and the RSS on
    exit (last call) goes to stdout.
    """
    import atexit
    import functools
    import importlib
    import threading

    stack, peak, calls, first_in, last_out = ["(between phases)"], {}, {}, {}, {}

    def sample() -> None:
        while True:
            label = stack[-1]
            peak[label] = max(peak.get(label, 0.0), _rss_mib())
            time.sleep(0.005)

    def wrap(mod, name: str) -> None:
        fn = getattr(mod, name)
        label = f"{mod.__name__.removeprefix('workbench.')}.{name}"

        @functools.wraps(fn)
        def phase(*args, **kwargs):
            first_in.setdefault(label, _rss_mib())
            calls[label] = calls.get(label, 0) + 1
            stack.append(label)
            try:
                return fn(*args, **kwargs)
            finally:
                stack.pop()
                last_out[label] = _rss_mib()

        setattr(mod, name, phase)

    for mod_name, name in PHASES:
        try:
            mod = importlib.import_module(mod_name)
        except ImportError:
            continue
        if callable(getattr(mod, name, None)):
            wrap(mod, name)

    def report() -> None:
        print(f"\n{_MARK} (MiB; peak: while the phase was the innermost one running)")
        print(f"{'phase':32s} {'calls':>5s} {'RSS in':>8s} {'peak':>8s} {'RSS out':>8s}")
        for label in [stack[0]] + [k for k in first_in]:
            print(
                f"{label:32s} {calls.get(label, ''):>5} {first_in.get(label, float('nan')):8.0f} "
                f"{peak.get(label, float('nan')):8.0f} {last_out.get(label, float('nan')):8.0f}"
            )

    atexit.register(report)
    threading.Thread(target=sample, daemon=True).start()
    if argv[:1] == ["collect"]:
        from workbench.results import collect

        collect(Path(argv[1]))
        return
    from workbench.__main__ import main

    sys.argv = ["workbench", *argv]
    sys.exit(main())


def main() -> None:
    if sys.argv[1:2] == [_CHILD]:
        phase_child(sys.argv[2:])
        return
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenario", nargs="+", choices=list(SCENARIOS), default=list(SCENARIOS), metavar="NAME"
    )
    ap.add_argument("--quick", action="store_true", help="matrix scenarios on 4 samples (DLC2)")
    ap.add_argument("--openfast-dir", default=None, help="folder of DLC1.outb ... DLC8.outb")
    ap.add_argument("--keep", action="store_true", help="keep the temporary job folder")
    ap.add_argument(
        "--phases",
        action="store_true",
        help="also sample each child's RSS per phase (load, prepare, filter, score, write) and "
        "print the table (the sampling thread slows the job a little)",
    )
    args = ap.parse_args()

    import workbench

    of_dir = Path(args.openfast_dir) if args.openfast_dir else find_shared_openfast()
    tmp = Path(tempfile.mkdtemp(prefix="bench_memory_"))
    env = {**os.environ, "WORKBENCH_EXPERIMENTS_DIR": str(tmp / "experiments")}
    env["PYTHONPATH"] = os.pathsep.join(
        [str(Path(workbench.__file__).resolve().parents[1])]
        + ([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])
    )
    print(f"workbench: {Path(workbench.__file__).resolve().parent}, {os.cpu_count()} CPUs")
    print(f"job folder: {tmp}; samples: {'4 (DLC2, --quick)' if args.quick else '32'}")
    print_load("at start")

    t = time.perf_counter()
    warm = run_child(
        [
            sys.executable,
            "-c",
            "from workbench.data import generate_records as g; g(progress=False)",
        ],
        env,
        tmp / "records.log",
    )
    if warm.returncode != 0:
        sys.exit(f"filling the record cache failed:\n{warm.tail}")
    print(f"record cache ready ({time.perf_counter() - t:.1f} s, unmeasured)")

    rows: list[tuple[str, str, str, str, str]] = []
    matrix_result: Path | None = None
    for name in args.scenario:
        sc = SCENARIOS[name]
        what = sc.what.replace("32-sample", "4-sample") if args.quick and sc.matrix else sc.what
        print(f"\n[{name}] {what}")
        if name == "matrix_openfast" and of_dir is None:
            msg = "skipped: no OpenFAST folder (../shared/data/openfast-iea15 absent)"
            print(msg)
            rows.append((name, "skipped", "", _target(sc), msg))
            continue
        if name == "collect":
            cmd, prep = _collect_command(matrix_result, args.quick, env, tmp, args.phases)
            if cmd is None:
                rows.append((name, "failed", "", _target(sc), prep))
                print(prep)
                continue
        else:
            overrides = tuple(o.format(openfast=of_dir) for o in sc.overrides)
            cmd = job_command(overrides, args.quick, sc.matrix, args.phases)
        shown = " ".join(Path(c).name if c == sys.executable else c for c in cmd)
        print(
            "command: "
            + (f"workbench.results.collect({cmd[-1]})" if sc.name == "collect" else shown)
        )
        print_load("before")
        m = run_child(cmd, env, tmp / f"{name}.log")
        print_load("after")
        if m.returncode != 0:
            print(f"FAILED (exit {m.returncode}):\n{m.tail}")
            rows.append((name, "failed", f"{m.wall_s:.0f} s", _target(sc), f"exit {m.returncode}"))
            continue
        if name == "matrix":
            matrix_result = _newest_result(tmp / "experiments")
        if args.phases:
            log = (tmp / f"{name}.log").read_text(errors="replace")
            print(log[log.find(_MARK) :].rstrip() if _MARK in log else "(no phase table)")
        verdict = _verdict(sc, m.peak_bytes, args.quick)
        peak = f"{m.peak_bytes / MiB:.0f} MiB ({m.peak_bytes / GB:.2f} GB)"
        print(f"peak RSS {peak}, wall {m.wall_s:.1f} s, target {_target(sc)}: {verdict}")
        rows.append((name, peak, f"{m.wall_s:.1f} s", _target(sc), verdict))

    print("\nscenario          peak RSS               wall      target     result")
    for r in rows:
        print(f"{r[0]:17s} {r[1]:22s} {r[2]:9s} {r[3]:10s} {r[4]}")
    print_load("at end")
    if args.keep:
        print(f"kept {tmp}")
    else:
        shutil.rmtree(tmp, ignore_errors=True)


def _target(sc: Scenario) -> str:
    return f"<= {sc.target_gb:.1f} GB" if sc.target_gb is not None else "none"


def _verdict(sc: Scenario, peak: int, quick: bool) -> str:
    if sc.target_gb is None:
        return "(no target)"
    if quick and sc.matrix:
        return "not judged (--quick: the target is for 32 samples)"
    return "reached" if peak <= sc.target_gb * GB else "NOT reached"


def _newest_result(root: Path) -> Path | None:
    found = sorted(root.rglob("result.nc"), key=lambda p: p.stat().st_mtime)
    return found[-1] if found else None


def _collect_command(matrix_result, quick, env, tmp, phases) -> tuple[list[str] | None, str]:
    """The collect child's command, after making the job files (unmeasured)."""
    if matrix_result is None:  # no matrix job ran in this invocation: run one, unmeasured
        print("running a matrix job first for its result.nc (unmeasured)")
        m = run_child(job_command(("case=matrix",), quick, True), env, tmp / "collect-job.log")
        if m.returncode != 0:
            return None, f"the matrix job failed: {m.tail}"
        matrix_result = _newest_result(tmp / "experiments")
    sweep = tmp / "sweep"
    m = run_child(
        [sys.executable, "-c", _MAKE_SWEEP, str(matrix_result), str(sweep)],
        env,
        tmp / "collect-make.log",
    )
    if m.returncode != 0:
        return None, f"making the job files failed: {m.tail}"
    if phases:
        return [sys.executable, __file__, _CHILD, "collect", str(sweep)], ""
    return [sys.executable, "-c", _COLLECT, str(sweep)], ""


if __name__ == "__main__":
    main()
