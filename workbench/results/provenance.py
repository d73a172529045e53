"""Provenance of a job: the run record, the git commit, package versions, host, seeds.

The record (:func:`provenance`) goes into ``run.json`` and, flattened
(:func:`provenance_attrs`), into the netCDF ``provenance_*`` attributes of the job's result:
the resolved config (YAML), the overrides, the git commit and dirty flag, package versions,
host, seeds, start/end time, status and wall time. The commit is found by :func:`git_commit`
(an environment variable, the git checkout the package runs from, the installed
distribution's metadata, a CI variable, in that order).
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import socket
import subprocess
from datetime import UTC, datetime
from functools import cache
from importlib import metadata
from pathlib import Path

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.analysis import KIND as ANALYSIS_KIND

PACKAGES = (
    "numpy",
    "scipy",
    "xarray",
    "netCDF4",
    "pydmd",
    "hydra-core",
    "omegaconf",
    "optuna",
    "moorpy",
    "openfast-io",
    "matplotlib",
)
#: Settings copied from each job's config into ``run_<name>`` variables and ``run.json``.
KEY_SETTINGS = {
    "case": ("case", "name"),
    "samples": ("case", "samples"),
    "model": ("model", "name"),
    "rank": ("model", "rank"),
    "window": ("model", "window"),
    "method": ("model", "method"),
    "refresh": ("model", "refresh"),
    "primary": ("filter", "primary"),
    "alpha": ("filter", "alpha"),
    "threshold_k": ("filter", "threshold_k"),
    "protocol": ("protocol", "identify_on"),
    "noise": ("sensors", "noise"),
    "data": ("data", "source"),
}
#: Environment variable naming the workbench's commit explicitly (it wins over every source).
COMMIT_VARIABLE = "WORKBENCH_GIT_COMMIT"
#: Commit variables of common CI services (GitHub, GitLab, Buildkite, CircleCI, Travis,
#: Bitbucket): the commit a CI job builds, used when nothing names the workbench's own.
CI_COMMIT_VARIABLES = (
    "GITHUB_SHA",
    "CI_COMMIT_SHA",
    "BUILDKITE_COMMIT",
    "CIRCLE_SHA1",
    "TRAVIS_COMMIT",
    "BITBUCKET_COMMIT",
)
#: Distribution name of the workbench (its installed metadata: PEP 610 ``direct_url.json``).
DISTRIBUTION = "workbench"


def now_iso() -> str:
    """Current UTC time, ISO 8601 with seconds."""
    return datetime.now(UTC).isoformat(timespec="seconds")


def source_folder() -> Path:
    """The folder holding the ``workbench`` package (a checkout's root, or site-packages)."""
    return Path(__file__).resolve().parents[2]


def _git(folder: Path, *args: str) -> str:
    try:
        p = subprocess.run(
            ["git", *args], cwd=folder, capture_output=True, text=True, timeout=20, check=False
        )
    except (OSError, subprocess.SubprocessError):
        return ""
    return p.stdout if p.returncode == 0 else ""


def checkout_commit(folder: Path) -> str:
    """HEAD of the git checkout whose root is ``folder`` ("" when it is not one's root).

    A folder inside another repository (site-packages of a virtual environment kept in a
    project's clone) is not the workbench's checkout: its commit would be the project's.
    """
    folder = Path(folder)
    if not (folder / "workbench").is_dir():
        return ""
    lines = _git(folder, "rev-parse", "--show-toplevel", "HEAD").split()
    if len(lines) != 2:
        return ""
    top, commit = lines
    try:
        same = Path(top).resolve() == folder.resolve()
    except OSError:
        same = False
    return commit if same else ""


def installed_commit(name: str = DISTRIBUTION) -> str:
    """The commit an installed distribution was built from, by its PEP 610 ``direct_url.json``.

    Parameters
    ----------
    name : str
        Distribution name.

    Returns
    -------
    str
        ``vcs_info.commit_id`` of a git install (``pip install git+https://...``); "" for
        anything else (a wheel, ``pip install .``, an editable install, no metadata).
    """
    try:
        text = metadata.distribution(name).read_text("direct_url.json")
    except (metadata.PackageNotFoundError, OSError):
        return ""
    try:
        info = json.loads(text) if text else {}
    except ValueError:
        return ""
    vcs = info.get("vcs_info") if isinstance(info, dict) else None
    if not isinstance(vcs, dict) or vcs.get("vcs") != "git":
        return ""
    return str(vcs.get("commit_id") or "").strip()


def git_commit(folder: Path | None = None) -> str:
    """The git commit of the workbench code that runs, from the first source that knows it.

    The sources, in order:

    1. ``$WORKBENCH_GIT_COMMIT`` (:data:`COMMIT_VARIABLE`): set it where nothing else can
       tell (a wheel or ``pip install .`` built from a clone, a container image);
    2. ``git rev-parse HEAD`` in ``folder`` when it is the root of a git checkout (a clone
       run in place or installed editable: :func:`checkout_commit`);
    3. the installed distribution's PEP 610 ``direct_url.json``, ``vcs_info.commit_id``
       (``pip install git+https://...@<ref>``: :func:`installed_commit`);
    4. the commit variable of a CI service (:data:`CI_COMMIT_VARIABLES`, e.g. ``GITHUB_SHA``):
       last, because in another project's CI it names that project's commit;
    5. ``"unknown"``.

    Parameters
    ----------
    folder : Path, optional
        Folder holding the ``workbench`` package (default :func:`source_folder`).

    Returns
    -------
    str
    """
    explicit = os.environ.get(COMMIT_VARIABLE, "").strip()
    if explicit:
        return explicit
    commit = checkout_commit(source_folder() if folder is None else Path(folder))
    commit = commit or installed_commit()
    if commit:
        return commit
    for var in CI_COMMIT_VARIABLES:
        if os.environ.get(var, "").strip():
            return os.environ[var].strip()
    return "unknown"


@cache
def git_state() -> dict[str, object]:
    """Commit, dirty flag and a hash of the uncommitted changes of the workbench's source.

    Returns
    -------
    dict
        ``git_commit`` (:func:`git_commit`; "unknown" when no source knows it), ``git_dirty``
        and ``git_diff_hash`` (hash of ``git diff HEAD`` of the tracked files; "" when clean).
        The last two come from the checkout the package runs from, when the commit recorded
        is its HEAD; otherwise (an installed copy) they are None and "".
    """
    folder = source_folder()
    commit = git_commit(folder)
    if commit == "unknown" or commit != checkout_commit(folder):
        return {"git_commit": commit, "git_dirty": None, "git_diff_hash": ""}
    diff = _git(folder, "diff", "HEAD", "--", "workbench", "conf", "pyproject.toml")
    return {
        "git_commit": commit,
        "git_dirty": bool(diff.strip()),
        "git_diff_hash": hashlib.sha256(diff.encode()).hexdigest()[:12] if diff.strip() else "",
    }


@cache
def package_versions() -> dict[str, str]:
    """Installed versions of the workbench's main dependencies (and Python)."""
    out = {"workbench": __version__, "python": platform.python_version()}
    for p in PACKAGES:
        try:
            out[p] = metadata.version(p)
        except metadata.PackageNotFoundError:
            out[p] = "not installed"
    return out


def key_settings(science: dict) -> dict[str, object]:
    """The settings listed in :data:`KEY_SETTINGS` (for tables of runs)."""
    out = {}
    for name, (group, key) in KEY_SETTINGS.items():
        val = (science.get(group) or {}).get(key)
        out[name] = ",".join(map(str, val)) if isinstance(val, list) else val
    out["job"] = science.get("job", "estimate")
    return out


def summarize(ds: xr.Dataset) -> dict[str, object]:
    """Headline numbers of a job result: overall RMSE (8 displacement channels), sample mean.

    Parameters
    ----------
    ds : xarray.Dataset
        A result of :func:`workbench.estimate.estimate`.

    Returns
    -------
    dict
        ``samples``, ``primary``, ``measure``, ``dmd_prior``, ``kalman``, ``ratio`` (over the
        measured displacement channels) and, where present, ``rts`` and ``physics_kf``; None
        for a number that is not finite (noise-free sensors: no ratio; an unmeasured channel:
        no measurement RMSE).
    """
    if ds.attrs.get("result_kind") == ANALYSIS_KIND:
        return {"kind": ANALYSIS_KIND}
    prim = ds.attrs["primary_filter"]
    o = ds["rmse_overall"].sel(group="displacements")
    extra = ("sample",) if "sample" in o.dims else ()
    dims = [d for d in o.dims if d != "estimator"]
    mean = o.mean(dims, skipna=False) if dims else o  # a sample without a number: n/a
    out: dict[str, object] = {
        "samples": int(ds.sizes.get("sample", 1)) if extra else 1,
        "primary": prim,
    }
    for label, est in (("measure", "measure"), ("dmd_prior", "dmd_prior"), ("kalman", prim)):
        out[label] = _finite(mean.sel(estimator=est))
    for est in ("rts", "physics_kf"):
        if est in ds["estimator"].values:
            out[est] = _finite(mean.sel(estimator=est))
    groups = list(ds["group"].values)
    basis = ds["rmse_overall"].sel(group="measured" if "measured" in groups else "displacements")
    basis = basis.mean([d for d in basis.dims if d != "estimator"], skipna=False)
    kal, meas = _finite(basis.sel(estimator=prim)), _finite(basis.sel(estimator="measure"))
    out["ratio"] = round(kal / meas, 6) if kal is not None and meas else None
    return out


def _finite(value) -> float | None:
    """A number for JSON: rounded, or None where it is not finite (NaN in JSON is invalid)."""
    v = float(value)
    return round(v, 6) if np.isfinite(v) else None


def seeds_of(ds: xr.Dataset) -> dict:
    """Sensor-noise seeds and the wave/wind seeds of the records, per sample."""
    out = {}
    for key, attr in (("noise", "noise_seeds"), ("record", "record_seeds")):
        try:
            out[key] = json.loads(ds.attrs.get(attr, "{}"))
        except ValueError:
            out[key] = {}
    return out


def provenance(
    *,
    config_yaml: str,
    overrides: list[str],
    swept: dict[str, object],
    job_hash: str,
    started: str,
    ended: str,
    status: str,
    wall_s: float,
    settings: dict | None = None,
    summary: dict | None = None,
    error: str = "",
    error_kind: str = "",
    seeds: dict | None = None,
    output_dir: str = "",
    served_from: str = "",
) -> dict[str, object]:
    """The provenance record of one job (``run.json`` and the netCDF ``provenance_*`` attrs).

    Parameters
    ----------
    config_yaml : str
        Resolved configuration (YAML).
    overrides : list of str
        Command-line and sweep overrides.
    swept : dict
        Swept parameters (dimension name to value).
    job_hash : str
        :func:`~workbench.results.store.config_hash` of the job.
    started, ended : str
        UTC times (ISO 8601).
    status : {"ok", "failed"}
        Outcome.
    wall_s : float
        Wall time, s.
    settings : dict, optional
        :func:`key_settings`.
    summary : dict, optional
        :func:`summarize` of the result.
    error, error_kind : str
        Message and kind ("user": bad input, "bug": anything else) of a failure.
    seeds : dict, optional
        Random seeds used.
    output_dir : str
        The job directory.
    served_from : str
        Job directory a store hit was computed in ("" when computed here).

    Returns
    -------
    dict
        Also host, pid, platform, package versions and the git state.
    """
    return {
        "status": status,
        "error": error,
        "error_kind": error_kind,
        "job_hash": job_hash,
        "overrides": list(overrides),
        "swept": swept,
        "settings": settings or {},
        "summary": summary or {},
        "config_yaml": config_yaml,
        "started": started,
        "ended": ended,
        "wall_s": round(float(wall_s), 3),
        "served_from": served_from,
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "platform": platform.platform(),
        "packages": package_versions(),
        "seeds": seeds or {},
        "output_dir": output_dir,
        **{k: v for k, v in git_state().items()},
    }


def provenance_attrs(prov: dict) -> dict[str, str]:
    """A provenance record as netCDF attributes: ``provenance_<key>``, dicts and lists as JSON."""
    out = {}
    for k, v in prov.items():
        if isinstance(v, dict | list) or isinstance(v, bool) or v is None:
            out[f"provenance_{k}"] = json.dumps(v, default=str)
        else:
            out[f"provenance_{k}"] = v
    return out
