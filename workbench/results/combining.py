"""Combining a multirun: its job files merged into one dataset along the swept dimensions.

:func:`combine` merges the job files of a multirun into one dataset along the swept
dimensions; per-run provenance becomes variables along those dimensions (``run_status``,
``run_config``, ...; netCDF cannot hold per-run dict attributes), and a failed job appears with
status ``failed``, its error message and NaN results — never silently missing.
:func:`collect` writes it as ``results.nc`` (and an analysis job's file as ``analysis.nc``).

Also here: reading a job directory (:func:`load_run`, :func:`job_records`) and the swept
parameters of a job (:func:`swept_from_overrides`, :func:`add_swept_dims`).
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.errors import DataError, WorkbenchError
from workbench.fsio import write_netcdf_atomic
from workbench.results.provenance import KEY_SETTINGS, now_iso
from workbench.results.store import RESULT, RUN_JSON, encoding_for

COMBINED = "results.nc"
#: Name of the analysis file a sweep's collector writes beside :data:`COMBINED`.
ANALYSIS = "analysis.nc"
#: Override keys that are not parameters of the result (no dimension).
NOT_SWEPT = ("hydra", "sweep", "save", "resume", "series", "sweep_name")
#: Swept keys that select samples: their jobs are combined along ``sample``, not a new dim.
SAMPLE_SELECTORS = ("case", "case_samples")

#: A job of a multirun: its directory, its record and the sample ids it holds (or was asked for).
Job = tuple[Path, dict, list[str]]


def swept_key(override_key: str) -> str:
    """NetCDF-friendly dimension name of an override key (``model.rank`` -> ``model_rank``)."""
    return override_key.lstrip("+~").replace(".", "_").replace("/", "_")


def parse_value(value: str) -> object:
    """An override value as int, float or str (for coordinates)."""
    for cast in (int, float):
        try:
            return cast(value)
        except ValueError:
            continue
    return value


def swept_from_overrides(overrides: list[str], exclude=NOT_SWEPT) -> dict[str, object]:
    """The swept parameters of a multirun job: ``{dim_name: value}`` from its task overrides.

    Parameters
    ----------
    overrides : list of str
        ``key=value`` overrides (``hydra.overrides.task``).
    exclude : tuple of str
        Keys (and key prefixes followed by a dot) that are not parameters.

    Returns
    -------
    dict
        Dimension name (``model_rank``) to value (int, float or str).
    """
    out: dict[str, object] = {}
    for o in overrides:
        if "=" not in o:
            continue
        k, v = o.split("=", 1)
        k = k.lstrip("+~")
        if any(k == e or k.startswith(e + ".") or k.startswith(e + "/") for e in exclude):
            continue
        out[swept_key(k)] = parse_value(v)
    return out


def add_swept_dims(ds: xr.Dataset, swept: dict[str, object]) -> xr.Dataset:
    """Give a job dataset length-1 dimensions for its swept parameters (for combining).

    Sample selections (``case``, ``case.samples``) get no dimension: jobs over different
    samples are combined along ``sample``.

    Parameters
    ----------
    ds : xarray.Dataset
        A job result.
    swept : dict
        Dimension name to value (:func:`swept_from_overrides`).

    Returns
    -------
    xarray.Dataset
    """
    for name, value in swept.items():
        if name in SAMPLE_SELECTORS or name in ds.dims or name in ds.variables:
            continue
        ds = ds.expand_dims({name: [value]})
        ds[name].attrs["long_name"] = f"swept parameter {name}"
    return ds


def load_run(job_dir: Path, with_data: bool = True) -> tuple[dict, xr.Dataset | None]:
    """The provenance (``run.json``) and result dataset (if any) of a job directory.

    Parameters
    ----------
    job_dir : Path
        A job directory.
    with_data : bool
        Also load ``result.nc`` (else the dataset is None).

    Returns
    -------
    tuple of (dict, xarray.Dataset or None)

    Raises
    ------
    DataError
        No or unreadable ``run.json``, or an unreadable ``result.nc``.
    """
    rj = Path(job_dir) / RUN_JSON
    if not rj.exists():
        raise DataError(f"{str(job_dir)!r} holds no run.json; expected a job directory.")
    try:
        prov = json.loads(rj.read_text())
    except (ValueError, UnicodeDecodeError):
        prov = None
    except OSError as exc:
        raise DataError(f"cannot read the job record {str(rj)!r}: {exc.strerror}.") from None
    if not isinstance(prov, dict) or "status" not in prov:
        raise DataError(
            f"the job record {str(rj)!r} is damaged (not the JSON a job writes); rerun the job "
            "or delete its folder."
        )
    res = Path(job_dir) / RESULT
    ds = None
    if with_data and res.exists():
        try:
            ds = xr.load_dataset(res)
        except (OSError, ValueError, RuntimeError, KeyError):
            raise DataError(
                f"the job result {str(res)!r} is damaged (not a readable netCDF file); rerun "
                "the job (resume=false) or delete its folder."
            ) from None
    return prov, ds


def job_dirs(root: Path) -> list[Path]:
    """Every job directory (holding ``run.json``) below ``root``, sorted; the store excluded."""
    root = Path(root)
    dirs = [p.parent for p in root.rglob(RUN_JSON) if ".store" not in p.parts]
    return sorted(dirs, key=_job_order)


def _job_order(d: Path) -> tuple:
    """Sort key: parent folders, then the Hydra job number that starts a job folder's name."""
    head = d.name.split("_", 1)[0]
    return (str(d.parent), int(head) if head.isdigit() else -1, d.name)


def job_records(root: Path) -> list[tuple[Path, dict]]:
    """Every job directory below ``root`` with its ``run.json`` record (:func:`job_dirs` order).

    A damaged record is returned as ``{"status": "damaged", "error": <sentence>, ...}``
    instead of stopping the listing.
    """
    out = []
    for d in job_dirs(Path(root)):
        try:
            out.append((d, load_run(d, with_data=False)[0]))
        except DataError as exc:
            out.append((d, _damaged(d, exc)))
    return out


def _damaged(job_dir: Path, exc: Exception) -> dict:
    """The record of a job whose ``run.json`` is damaged: failed, swept values from Hydra's copy.

    Hydra keeps the job's overrides in ``.hydra/overrides.yaml``; with them the failed job
    keeps its place in the combined grid.
    """
    import yaml

    try:
        overrides = yaml.safe_load((job_dir / ".hydra" / "overrides.yaml").read_text()) or []
    except (OSError, yaml.YAMLError):
        overrides = []
    overrides = [str(o) for o in overrides] if isinstance(overrides, list) else []
    return {
        "status": "damaged",
        "error": str(exc),
        "swept": swept_from_overrides(overrides),
        "overrides": overrides,
    }


def analyses(sweep_dir: Path) -> list[tuple[Path, xr.Dataset]]:
    """The finished analysis jobs (``job=analysis``) of a multirun, with their datasets.

    Parameters
    ----------
    sweep_dir : Path
        The multirun directory.

    Returns
    -------
    list of (Path, xarray.Dataset)
        Job directory and dataset (with its ``provenance_*`` attributes) of each.
    """
    out = []
    for d, prov in job_records(Path(sweep_dir)):
        if prov.get("settings", {}).get("job") == "analysis" and prov.get("status") == "ok":
            try:
                ds = load_run(d)[1]
            except DataError:
                continue  # a damaged analysis file: combine() reports it as a failed job
            if ds is not None:
                out.append((d, ds))
    return out


def collect(sweep_dir: Path) -> tuple[Path, xr.Dataset]:
    """Combine a multirun's job files and write ``results.nc`` into its directory atomically.

    An analysis job (``job=analysis``, :mod:`workbench.analysis`) is written as
    ``analysis.nc`` beside it (``analysis_<job dir>.nc`` when there are several).

    Returns
    -------
    tuple of (Path, xarray.Dataset)
        The file written and the combined dataset.
    """
    sweep_dir = Path(sweep_dir)
    found = analyses(sweep_dir)
    n_jobs = sum(
        1 for _, p in job_records(sweep_dir) if p.get("settings", {}).get("job") == "analysis"
    )
    written = []
    for d, a in found:  # named by the analysis jobs, not by the readable ones
        name = ANALYSIS if n_jobs == 1 else f"analysis_{d.name}.nc"
        write_netcdf_atomic(a, sweep_dir / name, encoding=encoding_for(a))
        written.append((sweep_dir / name, a))
    if written and len(written) == len(job_dirs(sweep_dir)):  # nothing but analyses
        return written[0]
    ds = combine(sweep_dir)
    path = sweep_dir / COMBINED
    write_netcdf_atomic(ds, path, encoding=encoding_for(ds))
    return path, ds


_META_STR = {
    "run_status": ("status", "job status: ok or failed (missing: no job ran for the setting)"),
    "run_error": ("error", "error message of a failed job"),
    "run_hash": ("job_hash", "hash of the job's resolved scientific config and code"),
    "run_started": ("started", "job start time, UTC"),
    "run_ended": ("ended", "job end time, UTC"),
    "run_served_from": ("served_from", "job directory a resumed result was computed in"),
    "run_host": ("host", "host the job ran on"),
    "run_git_commit": ("git_commit", "git commit of the workbench"),
    "run_git_dirty": ("git_dirty", "uncommitted changes in the workbench source"),
    "run_config": ("config_yaml", "resolved configuration of the job (YAML)"),
    "run_overrides": ("overrides", "command-line and sweep overrides of the job (JSON)"),
    "run_packages": ("packages", "package versions (JSON)"),
}


def combine(sweep_dir: Path) -> xr.Dataset:
    """Combine the job files of a multirun into one dataset along the swept dimensions.

    Parameters
    ----------
    sweep_dir : Path
        The multirun directory (job subdirectories with ``run.json`` and ``result.nc``).

    Returns
    -------
    xarray.Dataset
        Results along the swept dimensions, with per-run provenance variables along them
        (``run_status``, ``run_error``, ``run_hash``, ``run_dir``, ``run_config``,
        ``run_wall_s``, ``run_<setting>`` for the key settings, ...). A failed job has NaN
        results and its error in ``run_error``.

    Raises
    ------
    DataError
        If the directory holds no job files, or jobs that cannot be combined.
    """
    sweep_dir = Path(sweep_dir)
    records = job_records(sweep_dir)
    if not records:
        raise DataError(
            f"no job results under {str(sweep_dir)!r}; expected the directory of a multirun "
            "(python -m workbench -m ... or +sweep=...)."
        )
    jobs, oks, lost_analyses = _read_jobs(records)
    dims: list[str] = []
    for _, prov, _ in jobs:
        for k in prov.get("swept", {}):
            if k not in dims and k not in SAMPLE_SELECTORS:
                dims.append(k)
    by_sample = any(k in SAMPLE_SELECTORS for _, p, _ in jobs for k in p.get("swept", {}))
    groups = _groups(jobs, oks, dims)  # fills in the samples of damaged records
    union = _sample_union(jobs)
    combined = _merge([_along_samples(g, union) for g in groups.values()], sweep_dir, dims)
    dims = [k for k in dims if k in combined.dims]
    meta_dims = dims + (["sample"] if by_sample and "sample" in combined.dims else [])
    _add_run_variables(combined, jobs, dims, meta_dims, sweep_dir)
    for v in combined.variables.values():  # a job file's fixed string width must not truncate
        if v.dtype.kind in "USO":
            v.encoding.pop("dtype", None)
            v.encoding.pop("char_dim_name", None)
    combined.attrs.update(_combined_attrs(jobs, lost_analyses, dims, sweep_dir))
    return combined


def _read_jobs(records: list[tuple[Path, dict]]) -> tuple[list[Job], dict, list[dict]]:
    """The jobs to combine, the datasets of the ok ones (by index) and the lost analyses.

    Analysis jobs (``job=analysis``) are not combined (:func:`collect` writes them apart); one
    that gives no analysis file is reported. A damaged record is a failed job, never silently
    missing.
    """
    jobs: list[Job] = []
    oks: dict[int, xr.Dataset] = {}
    lost_analyses: list[dict] = []
    for d, prov in records:
        if prov.get("settings", {}).get("job") == "analysis":  # written by collect() apart
            why = _analysis_problem(d, prov)
            if why:
                lost_analyses.append({"dir": str(d), "error": why, "swept": {}})
            continue
        i = len(jobs)
        try:
            prov, ds = load_run(d) if prov.get("status") != "damaged" else (prov, None)
        except DataError as exc:
            prov, ds = {**prov, "status": "failed", "error": str(exc)}, None
        if prov.get("status") == "ok" and ds is None:
            prov = {**prov, "status": "failed", "error": "result.nc is missing"}
        if ds is not None and prov.get("status") == "ok":
            oks[i] = _clean(ds)
            samples = [str(v) for v in ds["sample"].values]
        else:
            samples = _samples_of(prov)
        jobs.append((d, prov, samples))
    return jobs, oks, lost_analyses


def _groups(jobs: list[Job], oks: dict, dims: list[str]) -> dict[tuple, list[xr.Dataset]]:
    """The job datasets grouped by their non-sample settings (to concatenate along sample).

    A failed job becomes NaN at its settings, shaped like the first ok job (with none ok, an
    empty dataset at its settings); one whose samples are unknown (a damaged record) gets
    those of that job, written back into ``jobs``.
    """
    groups: dict[tuple, list[xr.Dataset]] = {}
    template = next(iter(oks.values()), None)
    for i, (_, prov, samples) in enumerate(jobs):
        key = tuple(str(prov.get("swept", {}).get(k)) for k in dims)
        if i in oks:
            part = oks[i]
        elif template is not None:  # a failed job: NaN at its settings
            if not samples:  # unknown (a damaged record): those of the jobs that finished
                samples = [str(v) for v in template["sample"].values]
                jobs[i] = (jobs[i][0], prov, samples)
            t = template.isel({k: 0 for k in dims if k in template.dims}, drop=True)
            t = t.isel(sample=[0] * len(samples)).assign_coords(sample=samples)
            part = add_swept_dims(t.where(False), prov.get("swept", {}))
        else:  # no job finished: the failed jobs' settings alone (their run_* variables)
            part = add_swept_dims(xr.Dataset(), prov.get("swept", {}))
        groups.setdefault(key, []).append(part)
    return groups


def _sample_union(jobs: list[Job]) -> list[str]:
    """Every sample of the jobs, in the order of the sample matrix."""
    order = _matrix_order()
    union: list[str] = []
    for _, _, samples in jobs:
        union += [s_ for s_ in samples if s_ not in union]
    union.sort(key=lambda s_: order.get(s_, len(order)))
    return union


def _along_samples(members: list[xr.Dataset], union: list[str]) -> xr.Dataset:
    """One group's jobs concatenated along ``sample``, over the union of the samples."""
    g = (
        members[0]
        if len(members) == 1
        else xr.concat(members, dim="sample", combine_attrs="drop_conflicts", join="outer")
    )
    if "sample" in g.dims:
        keep = _unique_index(g["sample"].values)
        if len(keep) < g.sizes["sample"]:  # a sample in two jobs: the first one's (a copy)
            g = g.isel(sample=keep)
        if list(g["sample"].values) != union:  # missing samples become NaN (not 0)
            ints = [v for v, da in g.data_vars.items() if da.dtype.kind in "iub"]
            g = g.assign({v: g[v].astype("float32") for v in ints}).reindex(sample=union)
    return g


def _merge(parts: list[xr.Dataset], sweep_dir: Path, dims: list[str]) -> xr.Dataset:
    """The groups combined by their swept coordinates."""
    if not parts:
        return xr.Dataset()
    if len(parts) == 1:
        return parts[0]
    try:
        return xr.combine_by_coords(parts, combine_attrs="drop_conflicts")
    except (ValueError, TypeError) as exc:
        raise DataError(
            f"the jobs under {str(sweep_dir)!r} cannot be combined along "
            f"{', '.join(dims)} ({exc}); collect one sweep directory at a time."
        ) from None


def _add_run_variables(
    combined: xr.Dataset, jobs: list[Job], dims: list[str], meta_dims: list[str], sweep_dir: Path
) -> None:
    """Add each job's provenance as ``run_*`` variables along ``meta_dims`` (in place)."""
    shape = tuple(combined.sizes[k] for k in meta_dims)
    coords = [np.asarray(combined[k].values) for k in dims]
    names = list(_META_STR) + ["run_dir"] + [f"run_{k}" for k in KEY_SETTINGS]
    arrays = {v: np.full(shape, "", dtype=object) for v in names}
    arrays["run_status"][...] = "missing"
    wall = np.full(shape, np.nan)
    sv = np.asarray(combined["sample"].values).astype(str) if len(meta_dims) > len(dims) else None
    for d, prov, samples in jobs:
        swept = prov.get("swept", {})
        try:
            idx = tuple(_index(coords[i], swept[k]) for i, k in enumerate(dims))
        except (KeyError, IndexError):
            continue
        targets = [idx]
        if sv is not None:
            targets = [idx + (int(np.nonzero(sv == s_)[0][0]),) for s_ in samples if s_ in sv]
        for t in targets:
            for v, (key, _) in _META_STR.items():
                val = prov.get(key, "")
                arrays[v][t] = json.dumps(val) if isinstance(val, dict | list) else str(val)
            arrays["run_dir"][t] = str(d.relative_to(sweep_dir)) if d != sweep_dir else "."
            for k in KEY_SETTINGS:
                val = prov.get("settings", {}).get(k)
                arrays[f"run_{k}"][t] = "" if val is None else str(val)
            wall[t] = float(prov.get("wall_s", np.nan))
    descr = {
        **{v: long for v, (_, long) in _META_STR.items()},
        "run_dir": "job directory relative to the sweep directory",
        **{f"run_{k}": f"setting {'.'.join(p)} of the job" for k, p in KEY_SETTINGS.items()},
    }
    for v, arr in arrays.items():
        combined[v] = (meta_dims, arr.astype(str), {"long_name": descr[v]})
    combined["run_wall_s"] = (
        meta_dims,
        wall,
        {"units": "s", "long_name": "wall time of the job"},
    )


def _combined_attrs(
    jobs: list[Job], lost_analyses: list[dict], dims: list[str], sweep_dir: Path
) -> dict[str, object]:
    """The global attributes of a combined sweep (failed jobs listed)."""
    failed = [
        {"dir": str(d), "error": prov.get("error", ""), "swept": prov.get("swept", {})}
        for d, prov, _ in jobs
        if prov.get("status") != "ok"
    ] + lost_analyses
    return {
        "title": "W-DMD + Kalman state estimation: combined sweep",
        "Conventions": "CF-1.10",
        "jobs": len(jobs) + len(lost_analyses),
        "jobs_failed": len(failed),
        "failed_jobs": json.dumps(failed),
        "swept_dims": json.dumps(dims),
        "sweep_dir": str(sweep_dir),
        "combined_at": now_iso(),
        "workbench_version": __version__,
    }


def _analysis_problem(job_dir: Path, prov: dict) -> str:
    """Why an analysis job gives no analysis file ("" when it does)."""
    if prov.get("status") != "ok":
        return prov.get("error", "") or str(prov.get("status"))
    try:
        load_run(job_dir)
    except DataError as exc:
        return str(exc)
    return ""


def _samples_of(prov: dict) -> list[str]:
    """Sample ids a (failed) job was asked for, from its recorded settings."""
    from workbench.data.cases import select_samples

    sel = prov.get("settings", {}).get("samples")
    if sel is None or sel == "":
        return []
    items = sel.split(",") if isinstance(sel, str) else sel
    try:
        return [s.sample for s in select_samples([i.strip() for i in items])]
    except WorkbenchError:
        return []


def _matrix_order() -> dict[str, int]:
    from workbench.data.cases import sample_ids

    return {s: i for i, s in enumerate(sample_ids())}


def _unique_index(values: np.ndarray) -> list[int]:
    seen: dict[str, int] = {}
    for i, v in enumerate(values.astype(str)):
        seen.setdefault(v, i)
    return list(seen.values())


def _index(coord: np.ndarray, value: object) -> int:
    hits = np.nonzero(coord.astype(str) == str(value))[0]
    if hits.size == 0:
        raise IndexError(value)
    return int(hits[0])


def _clean(ds: xr.Dataset) -> xr.Dataset:
    """A job dataset without its per-job provenance attributes (they become variables)."""
    out = ds.copy(deep=False)
    out.attrs = {k: v for k, v in ds.attrs.items() if not k.startswith("provenance_")}
    return out
