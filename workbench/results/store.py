"""The content-keyed job store, and the files of one job.

Each job writes ``result.nc`` (the :func:`workbench.estimate.estimate` dataset with the swept
parameters added as length-1 dimensions) and ``run.json`` beside it, both atomically
(:mod:`workbench.fsio`). No pickles anywhere.

Resume: every finished job is also kept in a content-addressed store
(``<experiments>/.store/<hash>.nc``, hard-linked to the job file where the file system allows).
The hash (:func:`config_hash`) covers the job's resolved scientific configuration, the
workbench and generator versions, the git commit and the uncommitted changes of the source
tree, and the size and content of the OpenFAST input files, so a job is only served from the
store when the same code would compute the same result: a sweep killed half-way and started
again only computes what is missing.
"""

from __future__ import annotations

import hashlib
import json
import os
from pathlib import Path

import xarray as xr

from workbench import __version__
from workbench.data.cache import file_digest
from workbench.data.catalogue import case_file, case_file_runs
from workbench.errors import DataError
from workbench.fsio import link_atomic, write_json_atomic, write_netcdf_atomic
from workbench.results.provenance import git_state, provenance_attrs

RESULT = "result.nc"
RUN_JSON = "run.json"


def experiments_dir() -> Path:
    """Root of the experiment outputs (``$WORKBENCH_EXPERIMENTS_DIR`` or ``./experiments``)."""
    return Path(os.environ.get("WORKBENCH_EXPERIMENTS_DIR", "experiments"))


def data_fingerprint(science: dict) -> list:
    """Content digests of the OpenFAST files a config reads (empty for the built-in source).

    Every ``.out``/``.outb`` file of the data folder, the case file that names the samples of
    your own runs (``data.cases``, else ``cases.yaml|yml|csv`` in the folder) and the files it
    names elsewhere (subfolders, absolute paths) are keyed by their content
    (:func:`workbench.data.cache.file_digest`, remembered per inode, size and mtime_ns), so a
    file swapped for another of the same size written in the same second is noticed.
    """
    data = science.get("data", {}) or {}
    if data.get("source") != "openfast" or not data.get("dir"):
        return []
    folder = Path(str(data["dir"])).expanduser()
    if not folder.is_dir():
        return []
    nested = "/" in str(data.get("pattern", ""))  # files in subfolders (e.g. "{dlc}/run.outb")
    files = folder.rglob("*") if nested else folder.iterdir()
    digests = sorted(
        (str(p.relative_to(folder)), file_digest(p))
        for p in files
        if p.suffix.lower() in (".out", ".outb") and p.is_file()
    )
    return digests + _case_file_digests(folder, data.get("cases"), {n for n, _ in digests})


def _case_file_digests(folder: Path, given, have: set[str]) -> list:
    """Digests of the case file of your own runs and of the files it names beyond ``have``."""
    try:
        cases = case_file(folder, given)
    except DataError:  # the job itself says so, recorded as a failed job
        return [("case file", f"missing: {given}")]
    if cases is None:
        return []
    named = sorted(
        {str(p) for p in case_file_runs(cases, folder) if p.is_file()}
        - {str(folder / name) for name in have}
    )
    return [
        (f"case file {cases.name}", file_digest(cases)),
        *((name, file_digest(Path(name))) for name in named),
    ]


def config_hash(science: dict) -> str:
    """Stable hash of a job's scientific configuration and of the code that computes it.

    Parameters
    ----------
    science : dict
        The resolved config without the Hydra and output-only keys.

    Returns
    -------
    str
        16 hex digits.
    """
    from workbench.data.simulate import generator_version

    g = git_state()
    key = {
        "config": science,
        "workbench": __version__,
        "generator": generator_version(),
        "git": [g["git_commit"], g["git_diff_hash"]],
        "files": data_fingerprint(science),
    }
    text = json.dumps(key, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def store_path(job_hash: str) -> Path:
    """Where the job store keeps the result of a job hash."""
    return experiments_dir() / ".store" / f"{job_hash}.nc"


def encoding_for(ds: xr.Dataset) -> dict[str, dict]:
    """Compression for the time series (zlib level 1; masked samples compress to nothing)."""
    return {
        name: {"zlib": True, "complevel": 1, "shuffle": True}
        for name, v in ds.data_vars.items()
        if v.ndim >= 3 and v.dtype.kind == "f"
    }


def save_job(ds: xr.Dataset | None, prov: dict, job_dir: Path) -> Path:
    """Write a job's result (if any) and provenance atomically; keep ok results in the store.

    Parameters
    ----------
    ds : xarray.Dataset or None
        The job's result (None for a failed job).
    prov : dict
        Its :func:`~workbench.results.provenance.provenance`.
    job_dir : Path
        The job directory.

    Returns
    -------
    Path
        The ``run.json`` written.
    """
    job_dir = Path(job_dir)
    res = job_dir / RESULT
    if ds is not None:
        ds = ds.assign_attrs(provenance_attrs(prov))
        write_netcdf_atomic(ds, res, encoding=encoding_for(ds))
        if prov.get("status") == "ok" and not prov.get("served_from"):
            # same file where the file system allows (never rewritten)
            link_atomic(res, store_path(str(prov["job_hash"])))
    else:
        res.unlink(missing_ok=True)
    write_json_atomic(prov, job_dir / RUN_JSON)
    return job_dir / RUN_JSON


def from_store(job_hash: str) -> xr.Dataset | None:
    """The stored result of a job hash, or None (also when the stored file is unreadable)."""
    path = store_path(job_hash)
    if not path.exists():
        return None
    try:
        ds = xr.load_dataset(path)
    except (OSError, ValueError, RuntimeError, KeyError):
        return None  # a damaged store entry is recomputed, not trusted
    if ds.attrs.get("provenance_job_hash") != job_hash:
        return None  # not this job's complete result (damaged, or written by hand)
    return ds


def strip_swept(ds: xr.Dataset) -> xr.Dataset:
    """Remove the length-1 swept dimensions a stored job had (the new job adds its own)."""
    swept = json.loads(ds.attrs.get("provenance_swept", "{}") or "{}")
    for name in swept:
        if name in ds.dims and ds.sizes[name] == 1:
            ds = ds.isel({name: 0}, drop=True)
    return ds
