"""Where every number of the report comes from: input files, runs, configurations.

The report's input files (source, generator, commit), the run behind every point of a sweep
and the resolved configuration of every job.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.report.document import Table
from workbench.report.inputs import Inputs
from workbench.report.select import overall, setting


def provenance(inp: Inputs) -> list[Table]:
    """Where every number comes from: input files, per-setting runs (commit, hash, data).

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    list of Table
        The inputs of the report, then (for a sweep) the run behind each of its points.
    """
    rows = [_input_row(kind, path, getattr(inp, kind)) for kind, path in inp.paths.items()]
    files = Table(
        "provenance_inputs",
        "Inputs of this report",
        ["input", "file", "data source", "generator", "commit", "written"],
        rows,
        "The built-in simulator is a reduced-physics approximation of OpenFAST "
        "(workbench.data.simulate); OpenFAST inputs name their files in data source.",
    )
    out = [files]
    res = inp.results
    if res is not None and "point" in res.dims and "run_hash" in res:
        out.append(_points_table(res))
    return out


def _input_row(kind: str, path: object, ds: xr.Dataset) -> list:
    """One input file: kind, path, data source, generator, commit (dirty?), when written."""
    commit, source = _commit(ds), _source(ds)
    return [
        kind,
        str(path),
        source,
        str(ds.attrs.get("generator_version", "")),
        str(commit),
        str(ds.attrs.get("combined_at", ds.attrs.get("exported_at", ""))),
    ]


def _commit(ds: xr.Dataset) -> str:
    """The commit(s) an input was written at, flagged when the work tree had changes."""
    commit = str(ds.attrs.get("provenance_git_commit", ds.attrs.get("git_commit", "")))[:10]
    if not commit and "run_git_commit" in ds:
        commit = ",".join(sorted({str(v)[:10] for v in np.ravel(ds["run_git_commit"].values)}))
    dirty = ds.attrs.get("provenance_git_dirty", ds.attrs.get("git_dirty", ""))
    if "run_git_dirty" in ds:
        dirty = "True" if "True" in {str(v) for v in np.ravel(ds["run_git_dirty"].values)} else ""
    if str(dirty) == "True":
        commit = f"{commit} (uncommitted changes)"
    return commit


def _source(ds: xr.Dataset) -> str:
    """An input's data source (for a study export: that of its base configuration)."""
    source = str(ds.attrs.get("source", ""))
    if not source and ds.attrs.get("config_yaml"):  # a study export: its base config
        import yaml

        source = str(
            (yaml.safe_load(ds.attrs["config_yaml"]) or {}).get("data", {}).get("source", "")
        )
    return source


def _points_table(res: xr.Dataset) -> Table:
    """The run behind every point of a sweep: status, settings, commit, hash, directory."""
    return Table(
        "provenance_points",
        "Runs behind every number (one per point of the sweep)",
        [
            "point",
            "status",
            "samples",
            "protocol",
            "model",
            "rank",
            "window",
            "alpha",
            "refresh",
            "data",
            "commit",
            "job hash",
            "job directory",
        ],
        [_point_row(res, p) for p in map(str, res["point"].values)],
        "Each job's resolved configuration is stored in results.nc (run_config) and in "
        "its run.json; `python -m workbench.runs show <sweep>/<n>` prints it.",
    )


def _point_row(res: xr.Dataset, p: str) -> list:
    """One point of a sweep: its status, sample count, settings and job."""
    s = {"point": p}
    g = res["run_git_dirty"].sel(point=p).values if "run_git_dirty" in res else ""
    return [
        p,
        setting(res, s, "status"),
        int(np.isfinite(overall(res, s, "measure")).sum()),
        setting(res, s, "protocol"),
        setting(res, s, "model"),
        setting(res, s, "rank"),
        setting(res, s, "window"),
        setting(res, s, "alpha"),
        setting(res, s, "refresh"),
        setting(res, s, "data"),
        setting(res, s, "git_commit")[:10] + (" (dirty)" if str(g) == "True" else ""),
        setting(res, s, "hash")[:12],
        setting(res, s, "dir"),
    ]


def configurations(inp: Inputs) -> list[tuple[str, str]]:
    """The resolved configuration (YAML) of every job behind the report's numbers.

    Parameters
    ----------
    inp : Inputs
        Report inputs.

    Returns
    -------
    list of (str, str)
        (label, YAML) per point of the sweep (or per job), then the analysis job.
    """
    out = []
    res = inp.results
    if res is not None and "run_config" in res:
        cfg = res["run_config"]
        keep = [d for d in cfg.dims if d != "sample"]
        cfg = cfg.isel({d: 0 for d in cfg.dims if d == "sample"})
        if keep:
            stacked = cfg.stack(_job=keep)
            for i in range(stacked.sizes["_job"]):
                one = stacked.isel(_job=i)
                label = ", ".join(f"{d} = {one[d].item()}" for d in keep)
                out.append((f"results: {label}", str(one.item())))
        else:
            out.append(("results", str(cfg.item())))
    an = inp.analysis
    if an is not None and an.attrs.get("provenance_config_yaml"):
        out.append(("analysis (job=analysis)", str(an.attrs["provenance_config_yaml"])))
    return [(k, v) for k, v in out if v.strip()]
