"""Running one job: provenance, atomic job files, resume from the job store.

:func:`execute` serves a job from the store (:mod:`workbench.results.store`) when an identical
job finished before, else computes it; a failure is recorded as a failed job (multirun: the
other jobs go on) or raised. Either way the job's ``result.nc`` and ``run.json`` are written
(:func:`~workbench.results.store.save_job`) and a :class:`JobOutcome` returned.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import xarray as xr

from workbench.errors import WorkbenchError
from workbench.results.combining import add_swept_dims
from workbench.results.provenance import key_settings, now_iso, provenance, seeds_of, summarize
from workbench.results.store import config_hash, from_store, save_job, store_path, strip_swept


@dataclass
class JobOutcome:
    """What :func:`execute` did: status, result, provenance and whether it came from the store."""

    status: str
    ds: xr.Dataset | None
    prov: dict
    served: bool
    error: BaseException | None = None


def execute(
    compute: Callable[[], xr.Dataset],
    *,
    science: dict,
    config_yaml: str,
    overrides: list[str],
    swept: dict[str, object],
    job_dir: Path,
    resume: bool = True,
    catch: bool = False,
    save: bool = True,
) -> JobOutcome:
    """Run one job with provenance, atomic files and resume from the store.

    Parameters
    ----------
    compute : callable
        Returns the job's result dataset (called unless the store has it).
    science : dict
        Resolved scientific config (hashed).
    config_yaml : str
        The resolved config as YAML (provenance).
    overrides : list of str
        The job's overrides.
    swept : dict
        Swept parameters (length-1 dimensions of the result).
    job_dir : Path
        Where ``result.nc`` and ``run.json`` go.
    resume : bool
        Serve the result from the store when an identical job finished before.
    catch : bool
        Record a :class:`~workbench.errors.WorkbenchError` (or any exception) as a failed job
        instead of raising (multirun: the other jobs go on). Keyboard interrupts always raise.
    save : bool
        Write the job files (and the store entry); False computes and returns only.

    Returns
    -------
    JobOutcome
    """
    job_hash = config_hash(science)
    clock = (now_iso(), time.perf_counter())
    common = {
        "config_yaml": config_yaml,
        "overrides": overrides,
        "swept": swept,
        "job_hash": job_hash,
        "settings": key_settings(science),
        "output_dir": str(job_dir),
    }
    cached = from_store(job_hash) if resume else None
    if cached is not None:
        outcome = _served(cached, swept, common, clock)
    else:
        outcome = _computed(compute, swept, common, clock, catch)
    if save:
        save_job(outcome.ds, outcome.prov, job_dir)
    return outcome


def _served(cached: xr.Dataset, swept: dict, common: dict, clock: tuple) -> JobOutcome:
    """A store hit: the stored result with this job's swept dimensions and provenance."""
    origin = str(cached.attrs.get("provenance_output_dir", store_path(common["job_hash"])))
    ds = add_swept_dims(strip_swept(cached), swept)
    prov = _record(common, clock, "ok", ds, served_from=origin)
    return JobOutcome("ok", ds, prov, served=True)


def _computed(compute, swept: dict, common: dict, clock: tuple, catch: bool) -> JobOutcome:
    """Compute the job; a failure is recorded (``catch``) or raised."""
    try:
        ds = compute()
    except (Exception, KeyboardInterrupt) as exc:
        if isinstance(exc, KeyboardInterrupt) or not catch:
            raise
        kind = "user" if isinstance(exc, WorkbenchError) else "bug"
        msg = str(exc) if kind == "user" else f"{type(exc).__name__}: {exc}"
        prov = _record(common, clock, "failed", None, error=msg, error_kind=kind)
        return JobOutcome("failed", None, prov, served=False, error=exc)
    ds = add_swept_dims(ds, swept)
    return JobOutcome("ok", ds, _record(common, clock, "ok", ds), served=False)


def _record(common: dict, clock: tuple, status: str, ds: xr.Dataset | None, **extra) -> dict:
    """The job's provenance, ended now; with the summary and seeds of its result, if any."""
    started, t0 = clock
    ended, wall_s = now_iso(), time.perf_counter() - t0
    if ds is not None:
        extra.update(summary=summarize(ds), seeds=seeds_of(ds))
    return provenance(**common, started=started, ended=ended, status=status, wall_s=wall_s, **extra)
