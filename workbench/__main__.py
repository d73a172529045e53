"""``python -m workbench``: the Hydra entry point of one experiment or a sweep of them.

The default job is the paper's headline experiment: sample S5 (DLC2) on the built-in
simulator, W-DMD rank 6 with L = 100, ASTKF (with KF, STF, Sage–Husa and RTS alongside), the
causal measurement protocol, sigma = 0.5 sensor noise. It prints a table like the paper's
Table 4 (a Table-3-like one for several samples) and writes ``result.nc`` and ``run.json``
into the run directory (:mod:`workbench.results`).

``python -m workbench +sweep=rank`` (or ``-m key=a,b``) is a Hydra multirun: one job per
setting, each with its own files; a callback combines them into ``results.nc`` at the end
(:mod:`workbench.hydra_callbacks`). A job whose identical config finished before is served
from the job store (``resume=false`` recomputes). A failed job is recorded and the others go
on; the exit code is 2 when jobs failed on bad input, 1 on other failures.

Hydra stops here: the configuration becomes plain dataclasses and dicts, and the numerical
layers never see a ``DictConfig``.
"""

from __future__ import annotations

import logging
import os
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from workbench.config import (  # noqa: F401 - re-exported for the entry points and tests
    OUTPUT_KEYS,
    SHOWCASE,
    check_run_keys,
    conf_dir,
    estimation_config_from_cfg,
    num,
    run_hydra_app,
    samples_from_cfg,
    science_of,
    sensors_from_cfg,
    series_from_cfg,
    source_from_cfg,
)
from workbench.errors import ConfigError, StorageError
from workbench.summary import analysis_summary, fmt, fmt_pct, notes

log = logging.getLogger("workbench")

_conf_dir = conf_dir
_num = num


def _physics_cache():
    """The physics baselines of this process: the jobs of a sweep share their caches.

    Owned by the entry point (the numerical core has no module state); the estimates it
    memoises are keyed by everything they depend on.
    """
    from workbench.estimate.physics import PhysicsColumns

    if _PROCESS.get("physics") is None:
        _PROCESS["physics"] = PhysicsColumns()
    return _PROCESS["physics"]


#: Per-process caches of the entry point (worker processes have their own).
_PROCESS: dict = {}


def _with_rank_window(an, cfg: DictConfig, source):
    """The analysis plus the rank study on the Figs. 18-19 window (workbench.rank_window)."""
    import xarray as xr

    from workbench.rank_window import rank_window

    window = cfg.get("analysis", {}).get("rank_window")
    if window is None:
        return an
    log.info(f"the rank study on {window} (Figs. 18-19; workbench.rank_window)")
    rw = rank_window(
        estimation_config_from_cfg(cfg),
        source=source,
        sensors=sensors_from_cfg(cfg.sensors),
        window=str(window),
        seeds=num(cfg, "analysis.rank_seeds", int),
        progress=log.info,
    )
    return xr.merge([an, rw], combine_attrs="no_conflicts")


def _summary_line(outcome, swept: dict, wall: float) -> str:
    label = " ".join(f"{k}={v}" for k, v in swept.items()) or "job"
    if outcome.status != "ok":
        return f"{label}: FAILED - {outcome.prov.get('error', '')}"
    sm = outcome.prov["summary"]
    how = "from the store" if outcome.served else f"{wall:.1f} s"
    if sm.get("kind"):
        return f"{label}: {analysis_summary(outcome.ds)} [{how}]"
    return (
        f"{label}: {sm['samples']} sample(s), Measure {fmt(sm['measure'])} -> DMD prior "
        f"{fmt(sm['dmd_prior'])} -> {sm['primary']} {fmt(sm['kalman'])} "
        f"(Kalman/Measure {fmt(sm['ratio'], 3)}) [{how}]"
    )


def _other_methods(ds, sample: str) -> str:
    """One line: Kalman/Measure of the other filters, then of the baselines."""

    def ratios(names) -> str:
        have = [m for m in names if m in ds["estimator"].values and m != ds.attrs["primary_filter"]]
        r = ds["ratio_to_measure"].sel(sample=sample)
        return ", ".join(f"{m} {fmt(r.sel(estimator=m), 3)}" for m in have)

    line = (
        f"Kalman/Measure of the other methods: {ratios(('kf', 'stf', 'sage_husa', 'astkf', 'rts'))}"
    )
    base = ratios(("physics_kf", "physics_oracle", "kinematic_kf", "random_walk_kf", "lowpass"))
    return f"{line}; baselines: {base}." if base else f"{line}."


def run(cfg: DictConfig) -> int:
    """Run one job: estimate the configured samples, save the result, report it.

    Returns
    -------
    int
        0 when the job finished, 2 when it failed on bad input (multirun: recorded, not raised),
        1 when it failed otherwise.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from workbench.results import execute, swept_from_overrides

    t0 = time.perf_counter()
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    job_dir = Path(hc.runtime.output_dir)
    overrides = [str(o) for o in hc.overrides.task]
    swept = swept_from_overrides(overrides) if multirun else {}
    save = _num(cfg, "save", bool)

    job = str(cfg.get("job", "estimate"))
    outcome = execute(
        lambda: _compute(cfg, job),
        science=science_of(cfg),
        config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
        overrides=overrides,
        swept=swept,
        job_dir=job_dir,
        resume=_num(cfg, "resume", bool),
        catch=multirun,
        save=save,
    )
    wall = time.perf_counter() - t0
    if multirun:
        return _log_job(outcome, swept, wall)
    _print_job(outcome, job, job_dir / "result.nc" if save else None, wall)
    return 0


def _compute(cfg: DictConfig, job: str):
    """The job's result: the paper's analysis (``job=analysis``) or the estimation.

    Bad settings raise here, inside the job, so that a multirun records them as failed jobs.
    """
    from workbench.data import shared_records
    from workbench.estimate import estimate

    check_run_keys(cfg)
    if job not in ("estimate", "analysis"):
        raise ConfigError(f"job must be 'estimate' or 'analysis', got {job!r}.")
    if job == "analysis":
        from workbench.analysis import AnalysisConfig, paper_analysis

        log.info("the paper's single-window analyses of DLC1 and DLC2 (workbench.analysis)")
        source = source_from_cfg(cfg.data)
        an = paper_analysis(AnalysisConfig(rank=_num(cfg.model, "rank", int)), source=source)
        return _with_rank_window(an, cfg, source)
    samples = samples_from_cfg(cfg)
    est_cfg = estimation_config_from_cfg(cfg, samples)
    source = source_from_cfg(cfg.data)
    with shared_records(samples, source):  # the four samples of a DLC read its record once
        return estimate(
            samples,
            est_cfg,
            source=source,
            sensors=sensors_from_cfg(cfg.sensors),
            progress=log.info,
            physics_cache=_physics_cache(),
        )


def _log_job(outcome, swept: dict, wall: float) -> int:
    """One log line for a job of a multirun; its exit code (2: bad input, 1: other failure)."""
    line = _summary_line(outcome, swept, wall)
    (log.info if outcome.status == "ok" else log.error)(line)
    if outcome.status != "ok":
        return 2 if outcome.prov.get("error_kind") == "user" else 1
    return 0


def _print_job(outcome, job: str, result: Path | None, wall: float) -> None:
    """The report of a single run: the results table, notes, where the result went."""
    from workbench.cli import console
    from workbench.summary import results_table, samples_table

    ds = outcome.ds
    con = console()
    if job == "analysis":
        con.print(analysis_summary(ds))
    elif ds.sizes.get("sample", 1) == 1:
        con.print(results_table(ds))
        sample = str(ds["sample"].values[0])
        con.print(_other_methods(ds, sample))
        fe = ds["forecast_error"].sel(sample=sample).values
        con.print(
            "Forecast error of free runs from the posterior (1-5 s): "
            + ", ".join(fmt_pct(v) for v in fe)
            + "."
        )
    else:
        con.print(samples_table(ds))
    for line in notes(ds):
        con.print(f"[yellow]{line}[/yellow]", markup=True, highlight=False)
    if ds.attrs.get("protocol") == "truth":
        con.print(f"[yellow]Note: {ds.attrs['protocol_note']}.[/yellow]")
    if outcome.served:
        con.print(
            f"served from the job store (computed in {outcome.prov['served_from']}); "
            "resume=false recomputes."
        )
    if result is not None:
        con.print(f"result: {result}")
    con.print(f"done in {wall:.1f} s")


@hydra.main(config_path=_conf_dir(), config_name="config", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> int:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        return run(cfg)
    except Exception as exc:
        from workbench.cli import edge_failure

        failure = edge_failure(exc)
        if failure is None or os.environ.get("WORKBENCH_DEBUG"):
            raise
        storage = isinstance(exc, StorageError | OSError)
        if HydraConfig.get().mode == RunMode.MULTIRUN and not storage:  # the other jobs go on
            log.error(f"job failed: {exc}")
            return 2
        # a single run, or a sweep that cannot write: stop here (finished jobs are kept and
        # the same command resumes from the job store)
        print(failure[1], file=sys.stderr)
        sys.exit(failure[0])


def main() -> int:
    """Console-script entry point (``workbench``), same as ``python -m workbench``.

    Hydra's composition errors (unknown group option, unknown key, bad override syntax)
    become one sentence on stderr and exit code 2, like every other bad input
    (``WORKBENCH_DEBUG=1`` shows the traceback). After a multirun the exit code reflects the
    failed jobs (2: bad input, 1: other failures).
    """
    from workbench import hydra_callbacks

    return run_hydra_app(_hydra_main, lambda: hydra_callbacks.LAST_SWEEP.get("failed_kinds"))


if __name__ == "__main__":
    sys.exit(main())
