"""Running a study: the objective, the trials of this worker, the held-out evaluation.

Protocol (honest objective): every trial is scored on the *training* samples only
(:func:`evaluate`: the primary filter only, in chunks with an intermediate value after each,
median pruning). A setting the workbench refuses, or a diverged filter, fails its trial with an
``error`` attribute and the study goes on; anything else that stops a trial (Ctrl-C, a storage
fault) abandons it (:mod:`workbench.tune.resume`). :func:`run_study` then evaluates the best
trial and the defaults on the *held-out* samples (:func:`held_out`) and exports
(:mod:`workbench.tune.export`). A tuned config is exported only if the best trial beats the
defaults on the training objective (the RMSE; for two objectives the Pareto trial with the
lowest RMSE).

The functions here look each other up in this module at call time: patch (or hook, in the
fault-injection tests) :func:`evaluate` as ``workbench.tune.study.evaluate``.
"""

from __future__ import annotations

import json
import logging
import math
import time
import warnings
from collections.abc import Sequence
from dataclasses import replace

import numpy as np
import optuna
from omegaconf import DictConfig

from workbench.config import estimation_config_from_cfg, sensors_from_cfg, source_from_cfg
from workbench.errors import ConfigError, StorageError, WorkbenchError
from workbench.fsio import write_json_atomic
from workbench.tune.export import export
from workbench.tune.plan import Plan, make_pruner, plan_study
from workbench.tune.resume import (
    defaults_trial,
    enqueue_defaults,
    is_abandoned,
    n_counted,
    reclaim_abandoned,
    release_own,
    requeue_fixed,
    this_owner,
)
from workbench.tune.sampler import TrialSeededSampler, make_sampler
from workbench.tune.space import overrides_string, setting, suggest, with_values
from workbench.tune.storage import (
    first_line,
    make_storage,
    storage_fault,
    storage_faults,
    storage_kind,
    storage_where,
    study_paths,
)

log = logging.getLogger("workbench")


def evaluate(cfg: DictConfig, samples: list[str], chunk: int, report=None) -> dict[str, object]:
    """Score one setting on samples: primary filter only, in chunks (intermediate values).

    Parameters
    ----------
    cfg : DictConfig
        The experiment config with the trial's settings.
    samples : list of str
        Sample ids.
    chunk : int
        Samples per batched estimate call.
    report : callable, optional
        ``report(mean_so_far, n_done)`` after each chunk (may raise to prune).

    Returns
    -------
    dict
        ``rmse`` (mean overall RMSE, 8 displacement channels), ``per_sample`` (dict),
        ``refreshes`` (mean model refreshes per sample in the segment), ``wall_s``.
    """
    from workbench.estimate import estimate

    t0 = time.perf_counter()
    est_cfg = estimation_config_from_cfg(cfg)
    prim = next(f for f in est_cfg.filters if f.name == est_cfg.primary)
    est_cfg = replace(
        est_cfg,
        filters=(prim,),
        smoother=False,
        baseline=replace(est_cfg.baseline, physics=False, naive=False),
        keep_series=False,
        diagnostics=False,
    )
    source, sensors = source_from_cfg(cfg.data), sensors_from_cfg(cfg.sensors)
    per, refr = {}, []
    for i in range(0, len(samples), chunk):
        part = samples[i : i + chunk]
        ds = estimate(part, est_cfg, source=source, sensors=sensors)
        o = ds["rmse_overall"].sel(group="displacements", estimator=prim.name)
        for s_ in part:
            per[s_] = float(o.sel(sample=s_))
        refr += [float(v) for v in ds["refresh_count"].sel(estimator=prim.name).values]
        if report is not None:
            report(float(np.mean(list(per.values()))), len(per))
    return {
        "rmse": float(np.mean(list(per.values()))),
        "per_sample": per,
        "refreshes": float(np.mean(refr)),
        "wall_s": time.perf_counter() - t0,
    }


def open_study(plan: Plan, storage, owner: dict):
    """Create the study, or load it if it exists (safe when processes start it together).

    Parameters
    ----------
    plan : Plan
        The checked config.
    storage : optuna.storages.BaseStorage
        Its storage.
    owner : dict
        This process (:func:`~workbench.tune.resume.this_owner`).

    Returns
    -------
    (optuna.Study, bool)
        The study and whether this process created it.

    Raises
    ------
    ConfigError
        The study exists with another search space, objective or split.
    """
    inner = make_sampler(plan.st, plan.seed)
    kw = {
        "study_name": plan.name,
        "storage": storage,
        "sampler": TrialSeededSampler(inner, plan.seed, plan.worker, owner),
        "pruner": make_pruner(plan.st, plan.multi),
    }
    try:
        study = optuna.create_study(directions=["minimize"] * len(plan.names), **kw)
        created = True
    except optuna.exceptions.DuplicatedStudyError:
        study, created = optuna.load_study(**kw), False
    spec = json.loads(json.dumps(plan.spec))
    old = study.user_attrs.get("spec")
    if old is not None and old != {k: spec[k] for k in old if k in spec}:  # older specs: fewer
        what = ", ".join(k for k in old if old[k] != spec.get(k))
        raise ConfigError(
            f"study {plan.name!r} exists with different settings ({what}): a resumed study must "
            "compute what it computed; use another study.name (or delete its folder)."
        )
    if old is None:
        study.set_user_attr("spec", spec)
    return study, created


class _TrialFailed(Exception):
    """The objective's verdict on a trial: the setting failed (recorded as ``error``)."""


def make_objective(plan: Plan):
    """The Optuna objective of a plan: sample, score on the training samples, record.

    A setting the workbench refuses, or a numerical failure at the trial's settings, fails its
    trial (``error`` attribute; it counts, the study goes on); a storage fault or Ctrl-C stops
    the study (the trial is abandoned and run again on resume).
    """

    def objective(trial):
        try:
            return _score(trial, plan)
        except (optuna.TrialPruned, _TrialFailed):
            raise
        except Exception as exc:
            if storage_fault(exc, "") is not None:  # stopped from outside: run again
                _mark_abandoned(trial, exc)
                raise
            # a numerical failure at these settings (a singular matrix, a diverged filter):
            # the trial fails and counts, else a resume would sample it again and again
            msg = f"{type(exc).__name__}: {first_line(exc)}"
            trial.set_user_attr("error", msg)
            log.warning(f"trial {trial.number}: failed - {msg}", exc_info=True)
            raise _TrialFailed(msg) from exc
        except BaseException as exc:  # Ctrl-C: stopped from outside
            _mark_abandoned(trial, exc)
            raise

    return objective


def _score(trial, plan: Plan):
    """Sample a trial's settings, score them on the training samples, record the metrics."""
    t0 = time.perf_counter()
    values = suggest(trial, plan.params, plan.base)
    trial.set_user_attr("overrides", overrides_string(values))
    try:
        m = evaluate(with_values(plan.base, values), plan.train, plan.chunk, _reporter(trial, plan))
    except optuna.TrialPruned:
        log.info(f"trial {trial.number}: pruned [{time.perf_counter() - t0:.1f} s]")
        raise
    except WorkbenchError as exc:
        if isinstance(exc, StorageError):
            raise
        trial.set_user_attr("error", str(exc))
        log.warning(f"trial {trial.number}: failed - {exc}")
        raise _TrialFailed(str(exc)) from exc
    return _record(trial, plan, values, m)


def _mark_abandoned(trial, exc: BaseException) -> None:
    """Best effort: record why a trial stopped from outside (Optuna then fails it)."""
    try:
        trial.set_user_attr("abandoned", _stop_reason(exc))
    except Exception:  # noqa: BLE001 - the storage may be what failed
        log.debug("could not record why the trial stopped", exc_info=True)


def _reporter(trial, plan: Plan):
    """``report(mean_so_far, n_done)`` of a trial: intermediate values and median pruning."""

    def report(value, n_done):
        if plan.multi:
            return
        trial.report(value, n_done)
        if trial.should_prune():
            trial.set_user_attr("pruned_after_samples", n_done)
            raise optuna.TrialPruned()

    return report


def _record(trial, plan: Plan, values: dict, m: dict):
    """Store a scored trial's metrics and return its objective value(s)."""
    trial.set_user_attr("per_sample", m["per_sample"])
    trial.set_user_attr("refreshes", m["refreshes"])
    trial.set_user_attr("wall_s", m["wall_s"])
    if not math.isfinite(m["rmse"]):
        trial.set_user_attr("error", "the filter diverged (non-finite RMSE)")
        log.warning(f"trial {trial.number}: diverged")
        return tuple(float("nan") for _ in plan.names) if plan.multi else float("nan")
    vals = tuple(m[k] for k in plan.names)
    log.info(
        f"trial {trial.number}: "
        + ", ".join(f"{k} {v:.4g}" for k, v in zip(plan.names, vals, strict=True))
        + f" ({overrides_string(values, 4)}) [{m['wall_s']:.1f} s]"
    )
    return vals if plan.multi else vals[0]


def _stop_at(n_total: int):
    """Callback: stop once ``n_total`` trials count (abandoned ones do not)."""

    def callback(study, trial):  # noqa: ARG001 - Optuna's signature
        if n_counted(study) >= n_total:
            study.stop()

    return callback


def optimize(study, plan: Plan) -> None:
    """Run trials in this worker until the study has ``plan.n_total`` trials that count.

    The given parameters of abandoned trials (the defaults) are enqueued again first
    (:func:`~workbench.tune.resume.requeue_fixed`); a trial the objective fails does not stop
    the study.

    Parameters
    ----------
    study : optuna.Study
        The study (:func:`open_study`).
    plan : Plan
        The checked config (trials to reach, objective, ``study.timeout_s``).
    """
    if n_counted(study) >= plan.n_total:
        return
    requeue_fixed(study)
    st = plan.st
    study.optimize(
        make_objective(plan),
        n_trials=None,
        timeout=None if st.get("timeout_s") is None else float(st.timeout_s),
        callbacks=[_stop_at(plan.n_total)],
        catch=(_TrialFailed,),
        gc_after_trial=False,
    )


def run_study(cfg: DictConfig, given: Sequence[str] = ()) -> dict:
    """Run (or continue) the configured study in this worker, then evaluate and export.

    Parameters
    ----------
    cfg : DictConfig
        The composed ``tune`` configuration.
    given : sequence of str
        The command line's overrides (Hydra's task overrides): the tuned command repeats the
        ones that set the data and the experiment (:func:`~workbench.tune.export.tuned_command`).

    Returns
    -------
    dict
        The summary (best trial, held-out table, paths).

    Raises
    ------
    ConfigError
        A bad setting (nothing written).
    StorageError
        The study's storage or an export file cannot be read or written (one sentence).
    KeyboardInterrupt
        Ctrl-C; this process's running trial is marked abandoned first.
    """
    plan = plan_study(cfg)
    folder, conf_out = study_paths(plan.name)
    optuna.logging.set_verbosity(optuna.logging.ERROR)  # trial outcomes are logged here
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    owner = this_owner()
    with storage_faults(storage_where(plan.st, folder)):
        study, created = open_study(plan, make_storage(plan.st, folder), owner)
        reclaim_abandoned(study)
        if enqueue_defaults(study, plan.params, plan.base, created):
            log.info("the default (paper) settings are enqueued as the next trial")
        log.info(
            f"study {plan.name!r} ({storage_kind(plan.st)} storage): {n_counted(study)} of "
            f"{plan.n_total} trials finished; worker {plan.worker}, sampler {plan.st.sampler} "
            f"(seed {plan.seed}, re-seeded per trial), train {len(plan.train)} samples, "
            f"held-out {len(plan.test)}"
        )
        try:
            optimize(study, plan)
        except BaseException as exc:
            release_own(study, owner, _stop_reason(exc))
            raise
        summary = held_out(
            study, plan.params, plan.base, plan.train, plan.test, plan.chunk, plan.names
        )
        summary["given_overrides"] = list(given)
        paths = export(
            study,
            plan.params,
            summary,
            folder,
            conf_out,
            plan.base,
            plan.names,
            bool(plan.st.plots),
        )
    summary["paths"] = {k: str(v) for k, v in paths.items()}
    write_json_atomic(summary, folder / "summary.json")
    return summary


def _stop_reason(exc: BaseException) -> str:
    if isinstance(exc, KeyboardInterrupt):
        return "interrupted (Ctrl-C)"
    return f"stopped by {type(exc).__name__}: {first_line(exc)}"


def best_trial(study, names: tuple[str, ...]):
    """The best completed trial (two objectives: the Pareto trial with the lowest RMSE).

    Parameters
    ----------
    study : optuna.Study
        The study.
    names : tuple of str
        Objective names (the first is the RMSE).

    Returns
    -------
    optuna.trial.FrozenTrial
    """
    if len(names) == 1:
        return study.best_trial
    front = study.best_trials
    if not front:
        raise ValueError("no completed trial")
    return min(front, key=lambda t: t.values[0])


def held_out(study, params, base, train, test, chunk, names) -> dict:
    """Evaluate the best trial and the default (paper) settings; decide whether to export.

    The defaults' training score is their trial's (trial 0 of a new study); only when the
    defaults are outside the search space, or their trial did not complete, are they evaluated
    here. Cached in the study's user attributes (keyed by the best trial, the defaults trial
    and the test samples), so a re-export does not recompute.

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space (its defaults are the configured values).
    base : DictConfig
        The experiment config the trials started from.
    train, test : list of str
        Training and held-out samples.
    chunk : int
        Samples per batch.
    names : tuple of str
        Objective names.

    Returns
    -------
    dict
        Summary with ``heldout`` (mean RMSE per setting and split), the best trial and its
        settings, ``defaults_beaten`` (the best trial's training RMSE is below the defaults')
        and ``verdict``; ``best_overrides`` only when the defaults are beaten.
    """
    from optuna.trial import TrialState

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    complete = [t for t in complete if all(math.isfinite(v) for v in t.values)]
    out: dict = {
        "study": study.study_name,
        "n_trials": len(study.trials),
        "n_complete": len(complete),
        "n_abandoned": sum(is_abandoned(t) for t in study.trials),
        "objectives": list(names),
        "train": train,
        "test": test,
    }
    if not complete:
        counted = [t for t in study.trials if not is_abandoned(t)]
        errors = [t.user_attrs.get("error") for t in counted]
        if errors and all(errors) and any(t.user_attrs.get("defaults") for t in counted):
            # bad data or settings, not bad luck: the study cannot say anything
            raise WorkbenchError(f"every trial failed, the default settings too: {errors[0]}")
        log.warning("no completed trial yet: nothing to evaluate on the held-out samples")
        return out
    best, dtrial = best_trial(study, names), defaults_trial(study)
    tuned = _values_of(best, params, base)
    defaults = {
        p.key: p.default
        for p in params
        if not p.when or all(str(setting(base, k)) == str(v) for k, v in p.when.items())
    }
    table = _heldout_table(study, best, dtrial, tuned, defaults, base, train, test, chunk)
    heldout = {
        s: {sp: float(np.mean(list(v.values()))) for sp, v in d.items()} for s, d in table.items()
    }
    d_obj = dtrial.values[0] if dtrial else heldout["default"]["train"]
    beaten = best.values[0] < d_obj
    out.update(
        {
            "best_trial": best.number,
            "best_values": dict(zip(names, best.values, strict=True)),
            "best_settings": tuned,
            "default_settings": defaults,
            "defaults_trial": dtrial.number if dtrial else None,
            "defaults_objective": d_obj,
            "defaults_beaten": beaten,
            "verdict": _verdict(best, d_obj, beaten, names[0]),
            "heldout": heldout,
            "heldout_per_sample": table,
        }
    )
    if beaten:
        out["best_overrides"] = overrides_string(tuned)
    return out


def _heldout_table(study, best, dtrial, tuned, defaults, base, train, test, chunk) -> dict:
    """:func:`_evaluate_heldout`, cached in the study (keyed by both trials and the test)."""
    cached = study.user_attrs.get("heldout")
    key = {"best": best.number, "defaults": dtrial.number if dtrial else None, "test": test}
    if cached and cached.get("key") == key:
        return cached["table"]
    log.info(
        f"held-out evaluation of trial {best.number} and of the defaults on {len(test)} samples"
    )
    table = _evaluate_heldout(best, dtrial, tuned, defaults, base, train, test, chunk)
    study.set_user_attr("heldout", {"key": key, "table": table})
    return table


def _evaluate_heldout(best, dtrial, tuned, defaults, base, train, test, chunk) -> dict:
    """Per-sample RMSE of the best and the default settings on the train and test samples."""
    tuned_test = evaluate(with_values(base, tuned), test, chunk)["per_sample"]
    if dtrial is not None:
        d_train = dtrial.user_attrs.get("per_sample", {})
        d_test = tuned_test if dtrial.number == best.number else None
    else:
        d_train = evaluate(with_values(base, defaults), train, chunk)["per_sample"]
        d_test = None
    if d_test is None:
        d_test = evaluate(with_values(base, defaults), test, chunk)["per_sample"]
    return {
        "tuned": {"train": best.user_attrs.get("per_sample", {}), "test": tuned_test},
        "default": {"train": d_train, "test": d_test},
    }


def _verdict(best, d_obj: float, beaten: bool, objective: str) -> str:
    """One sentence: whether the best trial beats the defaults on the training objective."""
    b = best.values[0]
    if beaten:
        return (
            f"trial {best.number} beats the defaults on the training samples ({objective} "
            f"{b:.4f} < {d_obj:.4f}): tuned config exported."
        )
    return (
        f"no trial beats the defaults on the training samples (best: trial {best.number}, "
        f"{objective} {b:.4f} >= defaults {d_obj:.4f}): no tuned config exported; run more "
        "trials (a larger study.n_trials resumes the study)."
    )


def _values_of(trial, params, base) -> dict:
    by_name = {p.name: p for p in params}
    return {by_name[k].key: v for k, v in trial.params.items() if k in by_name}
