"""``python -m workbench.runs``: the run registry (list, show, compare, collect).

Every job directory (``run.json`` + ``result.nc``, :mod:`workbench.results`) under the
experiments folder (``$WORKBENCH_EXPERIMENTS_DIR`` or ``./experiments``) is a run. A run is
named by its short id — the launch id that ends its folder name, plus ``/<job number>`` inside
a sweep (``7594d7``, ``2bcf46/2``) — by its path (or any unique part of it), or by a prefix of
its job hash.

Commands::

    python -m workbench.runs list [--sweep NAME] [--status ok|failed] [--last N]
    python -m workbench.runs show RUN
    python -m workbench.runs compare RUN RUN ...
    python -m workbench.runs collect DIR

``collect`` is the combine step of a multirun by hand (e.g. after a sweep was killed, or for
jobs a cluster launcher ran); it writes ``DIR/results.nc``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from workbench.cli import console, exit_on_user_error
from workbench.errors import ConfigError, DataError
from workbench.results import collect, experiments_dir, job_records, load_run


def short_id(rel: str) -> str:
    """Short id of a run from its path relative to the experiments folder."""
    parts = Path(rel).parts
    if len(parts) >= 2 and parts[0] == "sweeps":
        launch = parts[-2].rsplit("_", 1)[-1]
        return f"{launch}/{parts[-1].split('_', 1)[0]}"
    return parts[-1].rsplit("_", 1)[-1] if parts else rel


def _short(dim: str) -> str:
    """``model_rank`` -> ``rank`` (the group prefix of a swept dimension dropped)."""
    for g in ("data_", "case_", "sensors_", "model_", "filter_", "protocol_"):
        if dim.startswith(g):
            return dim[len(g) :]
    return dim


def _sweep_of(rel: str) -> str:
    parts = Path(rel).parts
    return parts[1] if len(parts) >= 3 and parts[0] == "sweeps" else "-"


def _root(path: str | None) -> Path:
    root = Path(path) if path else experiments_dir()
    if not root.is_dir():
        raise DataError(
            f"no experiments folder at {str(root)!r}; run `python -m workbench` first or set "
            "WORKBENCH_EXPERIMENTS_DIR."
        )
    return root


def _runs(root: Path) -> list[tuple[str, dict]]:
    """Every run below ``root`` with its record; a damaged record is listed as damaged."""
    out = [(str(d.relative_to(root)), prov) for d, prov in job_records(root)]
    out.sort(key=lambda r: (r[1].get("started", ""), r[0]))
    return out


def resolve(name: str, root: Path) -> Path:
    """The job directory a run name refers to (path, unique part of a path, or hash prefix).

    Parameters
    ----------
    name : str
        Short id (``2bcf46/2``), path, unique part of a path, or job-hash prefix.
    root : Path
        The experiments folder.

    Returns
    -------
    Path

    Raises
    ------
    DataError
        If nothing or more than one run matches.
    """
    p = Path(name)
    for cand in (p, root / p):
        if cand.is_file() and cand.name in ("run.json", "result.nc"):
            return cand.parent
        if (cand / "run.json").exists():
            return cand
    runs = _runs(root)
    hits = [rel for rel, _ in runs if short_id(rel) == name]
    if not hits:
        hits = [
            rel for rel, prov in runs if name in rel or prov.get("job_hash", "").startswith(name)
        ]
    if len(hits) == 1:
        return root / hits[0]
    if not hits:
        raise DataError(
            f"no run matches {name!r} under {str(root)!r}; `python -m workbench.runs list` "
            "shows the runs."
        )
    exact = [h for h in hits if h.endswith(name)]
    if len(exact) == 1:
        return root / exact[0]
    raise DataError(
        f"{name!r} matches {len(hits)} runs (e.g. {hits[0]!r} and {hits[1]!r}); give more of "
        "the path."
    )


def _fmt(v: object, digits: int = 4) -> str:
    if v is None or v == "":
        return ""
    if isinstance(v, float):
        return f"{v:.{digits}f}"
    return str(v)


def cmd_list(args) -> int:
    """Table of the runs: status, key settings, overall RMSE, wall time."""
    from rich.table import Table

    root = _root(args.dir)
    runs = _runs(root)
    if args.sweep:
        runs = [r for r in runs if r[0].startswith(f"sweeps/{args.sweep}/")]
    if args.status:
        runs = [r for r in runs if r[1].get("status") == args.status]
    if args.last:
        runs = runs[-args.last :]
    con = console()
    if not runs:
        con.print(f"no runs under {root}.")
        return 0
    from rich import box

    tab = Table(
        title=f"runs under {root} ({len(runs)}; show and compare take the id)",
        box=box.SIMPLE_HEAD,
        pad_edge=False,
    )
    for c in ("id", "sweep", "started", "status", "setting"):
        tab.add_column(c, no_wrap=True)
    tab.add_column("swept", no_wrap=True, overflow="ellipsis", max_width=24)
    for c in ("n", "Kalman", "K/M", "wall"):
        tab.add_column(c, justify="right", no_wrap=True)
    for rel, prov in runs:
        st, sm = prov.get("settings", {}), prov.get("summary", {})
        status = prov.get("status", "?")
        status = (
            f"[red]{status}[/red]"
            if status != "ok"
            else ("ok (store)" if prov.get("served_from") else "ok")
        )
        setting = (
            f"{st.get('model', '')} r{st.get('rank', '')} L{st.get('window', '')} "
            + str(st.get("protocol", ""))[:5]
        )
        swept = ",".join(f"{_short(k)}={v}" for k, v in prov.get("swept", {}).items())
        tab.add_row(
            short_id(rel),
            _sweep_of(rel),
            prov.get("started", "")[5:16].replace("T", " "),
            status,
            setting,
            swept or "-",
            _fmt(sm.get("samples")),
            _fmt(sm.get("kalman")),
            _fmt(sm.get("ratio"), 3),
            _fmt(prov.get("wall_s"), 1),
        )
    con.print(tab)
    for rel, prov in runs:
        if prov.get("status") == "damaged":
            con.print(f"[red]damaged run record[/red] {rel}: {prov['error']}", highlight=False)
    return 0


def cmd_show(args) -> int:
    """Provenance and results of one run."""
    from rich.table import Table

    root = _root(args.dir) if args.dir or experiments_dir().is_dir() else Path(".")
    job = resolve(args.run, root)
    prov, ds = load_run(job)
    con = console()
    tab = Table(title=f"run {job}", show_header=False)
    tab.add_column("key", style="bold")
    tab.add_column("value", overflow="fold")
    try:
        tab.add_row("id", short_id(str(job.relative_to(root))))
    except ValueError:
        pass
    for k in (
        "status",
        "error",
        "started",
        "ended",
        "wall_s",
        "job_hash",
        "served_from",
        "host",
        "git_commit",
        "git_dirty",
    ):
        if prov.get(k) not in (None, ""):
            tab.add_row(k, str(prov[k]))
    tab.add_row("overrides", " ".join(prov.get("overrides", [])) or "(none)")
    for k, v in prov.get("settings", {}).items():
        tab.add_row(f"setting {k}", _fmt(v))
    pk = prov.get("packages", {})
    tab.add_row("packages", ", ".join(f"{k} {v}" for k, v in pk.items()))
    con.print(tab)
    if ds is not None and ds.attrs.get("result_kind") == "paper_analysis":
        from workbench.summary import analysis_summary

        con.print(analysis_summary(ds))
    elif ds is not None:
        from workbench.summary import results_table, samples_table

        sq = (
            ds.squeeze(drop=True) if any(ds.sizes[d] == 1 for d in ds.dims if d != "sample") else ds
        )
        if "sample" not in sq.dims:
            sq = ds.isel({d: 0 for d in ds.dims if ds.sizes[d] == 1 and d != "sample"}, drop=True)
        con.print(results_table(sq) if sq.sizes.get("sample", 1) == 1 else samples_table(sq))
    if args.config:
        con.print(prov.get("config_yaml", ""), markup=False, highlight=False)
    else:
        con.print("(--config prints the resolved configuration)")
    return 0


def cmd_compare(args) -> int:
    """Table across runs: the settings that differ, then overall RMSE per estimator."""
    from rich.table import Table

    root = _root(args.dir) if args.dir or experiments_dir().is_dir() else Path(".")
    jobs = [resolve(r, root) for r in args.runs]
    loaded = [load_run(j) for j in jobs]
    loaded = [(p, ds if ds is None or "rmse_overall" in ds else None) for p, ds in loaded]
    settings = [p.get("settings", {}) for p, _ in loaded]
    keys = [k for k in settings[0] if len({json.dumps(s.get(k)) for s in settings}) > 1]
    estimators: list[str] = []
    for _, ds in loaded:
        if ds is not None:
            estimators += [str(e) for e in ds["estimator"].values if str(e) not in estimators]
    # each variant's own prior stays in the result file; the table shows the primary's
    estimators = [e for e in estimators if e == "dmd_prior" or not e.endswith("_prior")]
    labels = []
    for job in jobs:
        try:
            labels.append(short_id(str(job.relative_to(root))))
        except ValueError:
            labels.append(str(job))
    runs_tab = Table(title="runs compared")
    for col in ("run", *keys, "status", "samples"):
        runs_tab.add_column(col, no_wrap=col == "run")
    # one row per estimator, one column per run: the baselines make the estimator list long
    tab = Table(title="overall RMSE (8 displacement channels, normalized; mean over samples)")
    tab.add_column("estimator", no_wrap=True)
    cols = []
    for label, (prov, ds), st in zip(labels, loaded, settings, strict=True):
        n, vals = "", {}
        if ds is not None:
            o = ds["rmse_overall"].sel(group="displacements")
            o = o.mean([d for d in o.dims if d != "estimator"])
            vals = {str(e): f"{float(o.sel(estimator=e)):.4f}" for e in o["estimator"].values}
            n = str(ds.sizes.get("sample", 1))
        runs_tab.add_row(label, *(_fmt(st.get(k)) for k in keys), prov.get("status", "?"), n)
        tab.add_column(label, justify="right")
        cols.append(vals)
    for e in estimators:
        tab.add_row(e, *(c.get(e, "") for c in cols))
    con = console()
    con.print(runs_tab)
    con.print(tab)
    if not keys:
        con.print("(the runs have the same key settings; see `show --config` for the rest)")
    return 0


def cmd_collect(args) -> int:
    """Combine a multirun's job files into DIR/results.nc."""
    from workbench.hydra_callbacks import jobs_table

    d = Path(args.dir)
    if not d.is_dir():
        raise DataError(f"{str(d)!r} is not a directory; give a sweep directory.")
    path, ds = collect(d)
    provs = [prov for _, prov in job_records(d)]
    con = console()
    con.print(jobs_table(provs, title=f"sweep {d}"))
    dims = ", ".join(f"{k} {v}" for k, v in ds.sizes.items())
    con.print(
        f"combined {ds.attrs.get('jobs', 0)} job(s) ({ds.attrs.get('jobs_failed', 0)} failed)"
        f" into {path} ({dims})."
    )
    return 0


def build_parser() -> argparse.ArgumentParser:
    """The command-line parser."""
    ap = argparse.ArgumentParser(
        prog="python -m workbench.runs",
        description="The run registry of the workbench: list, show, compare and collect runs.",
    )
    ap.add_argument(
        "--dir", help="experiments folder (default: $WORKBENCH_EXPERIMENTS_DIR or ./experiments)"
    )
    sub = ap.add_subparsers(dest="command", required=True)
    p = sub.add_parser("list", help="runs with status, key settings and overall RMSE")
    p.add_argument("--sweep", help="only the runs of this sweep name (e.g. rank)")
    p.add_argument("--status", choices=("ok", "failed", "damaged"))
    p.add_argument("--last", type=int, help="only the last N runs")
    p.set_defaults(func=cmd_list)
    p = sub.add_parser("show", help="provenance and results of one run")
    p.add_argument("run", help="run path, a unique part of it, or a job-hash prefix")
    p.add_argument("--config", action="store_true", help="print the resolved configuration")
    p.set_defaults(func=cmd_show)
    p = sub.add_parser("compare", help="a table across runs")
    p.add_argument("runs", nargs="+")
    p.set_defaults(func=cmd_compare)
    p = sub.add_parser("collect", help="combine a sweep's job files into DIR/results.nc")
    p.add_argument("dir")
    p.set_defaults(func=cmd_collect)
    return ap


@exit_on_user_error
def main(argv: list[str] | None = None) -> int:
    """Entry point of ``python -m workbench.runs``."""
    args = build_parser().parse_args(argv)
    if args.command == "compare" and len(args.runs) < 2:
        raise ConfigError("compare needs at least two runs.")
    return int(args.func(args))


if __name__ == "__main__":
    sys.exit(main())
