"""``python -m workbench.tune``: Optuna studies of the filter settings (the edge layer).

Optuna (5.x) is driven from this Hydra entry point, not through the hydra-optuna-sweeper
plugin (whose release pins optuna < 3 and breaks with SQLite storage). ``conf/tune.yaml`` holds
the experiment groups the trials start from and ``conf/study/`` the studies: search space,
sampler (TPE default, CMA-ES, random), pruner, objective, number of trials, storage, and the
train/test split.

Protocol (honest objective): every trial is scored on the *training* samples only (default:
segments A and B of every DLC, 16 samples), the mean overall RMSE over the 8 displacement
channels of the primary filter, in chunks of ``study.chunk`` samples with an intermediate value
after each (median pruning). The best trial and the paper's default settings are then
evaluated on the *held-out* samples (segments C and D); both numbers are stored and printed.
Trials run the primary filter only (no side-by-side variants, no smoother, no physics baseline,
no diagnostics) — the quantity tuned is exactly the reported one.

Storage: an SQLite file (``experiments/studies/<name>/study.db``) by default, resumed with
``load_if_exists``; ``study.n_trials`` is the *total*: a stopped study started again continues
until that many trials are finished. ``study.storage=journal`` uses an Optuna journal file,
safe for several worker processes on one study::

    python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib

Each worker seeds its sampler with ``study.seed + worker`` (recorded on every trial).

Export (``experiments/studies/<name>/``): ``trials.nc`` (trial x parameters, metrics, states,
intermediate values, per-sample RMSE, and the held-out table), ``best_overrides.txt`` (a
command line), ``summary.json``, the tuned configs ``experiments/studies/conf/filter/
tuned_<name>.yaml`` and ``.../model/tuned_<name>.yaml`` (``python -m workbench
filter=tuned_<name> model=tuned_<name>`` picks them up through the search path of
``conf/config.yaml``), and PNG figures (optimisation history, parameter importances, parallel
coordinates, contour, intermediate values; the Pareto front for two objectives).
"""

from __future__ import annotations

import json
import logging
import math
import sys
import time
import warnings
from dataclasses import dataclass, field, replace
from pathlib import Path

import hydra
import numpy as np
from omegaconf import DictConfig, OmegaConf

from workbench.config import (
    conf_dir,
    estimation_config_from_cfg,
    num,
    run_hydra_app,
    sensors_from_cfg,
    source_from_cfg,
)
from workbench.errors import ConfigError, WorkbenchError, close_matches

log = logging.getLogger("workbench")
OBJECTIVES = {
    "rmse": ("rmse",),
    "rmse+refresh": ("rmse", "refreshes"),
    "rmse+time": ("rmse", "wall_s"),
}
SAMPLERS = ("tpe", "cmaes", "random")
PRUNERS = ("median", "none")
TYPES = ("float", "int", "categorical")


@dataclass(frozen=True)
class Param:
    """One dimension of the search space.

    Attributes
    ----------
    name : str
        Optuna parameter name (short, for plots).
    key : str
        Config path it sets (``filter.alpha``).
    type : {"float", "int", "categorical"}
    low, high : float, optional
        Bounds (float, int).
    log : bool
        Log-uniform sampling.
    choices : tuple, optional
        Categorical choices.
    when : dict
        Conditions ``{config path: value}``: the parameter is sampled only when every other
        sampled (or configured) setting matches.
    default : object
        The configured value (the paper's), used for the default-settings evaluation.
    """

    name: str
    key: str
    type: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple | None = None
    when: dict = field(default_factory=dict)
    default: object = None


def _get(cfg: DictConfig, key: str):
    node: object = cfg
    for part in key.split("."):
        if not isinstance(node, DictConfig) or part not in node:
            return _MISSING
        node = node[part]
    return node


_MISSING = object()


def parse_space(space: dict, cfg: DictConfig) -> list[Param]:
    """Validate a study's search space against the experiment config.

    Parameters
    ----------
    space : dict
        ``{name: {key, type, low, high, log, choices, when}}``; a None entry is dropped.
    cfg : DictConfig
        The experiment configuration the keys refer to.

    Returns
    -------
    list of Param

    Raises
    ------
    ConfigError
        One sentence naming the malformed entry.
    """
    if isinstance(space, DictConfig):
        space = OmegaConf.to_container(space, resolve=True)  # type: ignore[assignment]
    if not isinstance(space, dict) or not space:
        raise ConfigError("study.space must be a non-empty mapping of parameter names.")
    out = []
    keys = _all_keys(cfg)
    for name, spec in space.items():
        if spec is None:
            continue
        where = f"search space entry {name!r}"
        if isinstance(spec, DictConfig):
            spec = OmegaConf.to_container(spec, resolve=True)
        if not isinstance(spec, dict):
            raise ConfigError(f"{where} must be a mapping with key and type, got {spec!r}.")
        unknown = set(spec) - {"key", "type", "low", "high", "log", "choices", "when"}
        if unknown:
            raise ConfigError(f"{where} has unknown field(s) {sorted(unknown)}.")
        key, typ = spec.get("key"), spec.get("type")
        if not isinstance(key, str) or _get(cfg, key) is _MISSING:
            raise ConfigError(
                f"{where}: key {key!r} is not a setting of the experiment"
                f"{close_matches(str(key), keys)}."
            )
        if typ not in TYPES:
            raise ConfigError(f"{where}: type must be one of {', '.join(TYPES)}, got {typ!r}.")
        default = _get(cfg, key)
        when = spec.get("when") or {}
        if not isinstance(when, dict) or any(_get(cfg, k) is _MISSING for k in when):
            raise ConfigError(f"{where}: when must map existing settings to values, got {when!r}.")
        if typ == "categorical":
            choices = spec.get("choices")
            if not isinstance(choices, list | tuple) or not choices:
                raise ConfigError(
                    f"{where}: a categorical parameter needs a non-empty choices list."
                )
            out.append(
                Param(name, key, typ, choices=tuple(choices), when=dict(when), default=default)
            )
            continue
        low, high, lg = spec.get("low"), spec.get("high"), bool(spec.get("log", False))
        for b, v in (("low", low), ("high", high)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{where}: {b} must be a finite number, got {v!r}.")
        if typ == "int" and not (float(low).is_integer() and float(high).is_integer()):
            raise ConfigError(f"{where}: an int parameter needs integer bounds, got {low}, {high}.")
        if not low < high:
            raise ConfigError(f"{where}: low ({low}) must be below high ({high}).")
        if lg and low <= 0:
            raise ConfigError(f"{where}: a log-scale parameter needs low > 0, got {low}.")
        out.append(
            Param(name, key, typ, float(low), float(high), lg, when=dict(when), default=default)
        )
    if not out:
        raise ConfigError("study.space has no parameters left (all entries are null).")
    return out


def _all_keys(cfg: DictConfig, prefix: str = "") -> list[str]:
    out = []
    for k, v in cfg.items():
        path = f"{prefix}{k}"
        out.append(path)
        if isinstance(v, DictConfig):
            out += _all_keys(v, path + ".")
    return out


def suggest(trial, params: list[Param], cfg: DictConfig) -> dict[str, object]:
    """Sample a trial's settings (conditional parameters only where their condition holds).

    Parameters
    ----------
    trial : optuna.Trial
        The trial.
    params : list of Param
        The search space.
    cfg : DictConfig
        The experiment config (the values of settings that are not searched).

    Returns
    -------
    dict
        Config path to value.
    """
    values: dict[str, object] = {}
    for p in params:
        if any(str(values.get(k, _get(cfg, k))) != str(v) for k, v in p.when.items()):
            continue
        if p.type == "categorical":
            values[p.key] = trial.suggest_categorical(p.name, list(p.choices))
        elif p.type == "int":
            values[p.key] = trial.suggest_int(p.name, int(p.low), int(p.high), log=p.log)
        else:
            values[p.key] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    return values


def with_values(cfg: DictConfig, values: dict[str, object]) -> DictConfig:
    """A copy of ``cfg`` with the given settings (config paths) replaced.

    Parameters
    ----------
    cfg : DictConfig
        The configuration (resolved into the copy).
    values : dict
        Config path to value.

    Returns
    -------
    DictConfig
    """
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for k, v in values.items():
        OmegaConf.update(out, k, v, merge=False)
    return out


def overrides_string(values: dict[str, object], digits: int | None = None) -> str:
    """The settings as a command line of Hydra overrides.

    Parameters
    ----------
    values : dict
        Config path to value.
    digits : int, optional
        Significant digits of floats (default: exact, the shortest round-trip repr).

    Returns
    -------
    str
    """

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.{digits}g}" if digits else repr(v)
        return str(v)

    return " ".join(f"{k}={fmt(v)}" for k, v in values.items())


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
        physics=False,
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


def study_paths(name: str) -> tuple[Path, Path]:
    """The study folder and the shared tuned-config folder."""
    from workbench.results import experiments_dir

    root = experiments_dir() / "studies"
    return root / name, root / "conf"


def make_storage(st: DictConfig, folder: Path):
    """The Optuna storage of a study config (SQLite file by default, or a journal file).

    Parameters
    ----------
    st : DictConfig
        The study config (``storage``: sqlite, journal or a URL).
    folder : Path
        The study folder (created).

    Returns
    -------
    str or optuna.storages.JournalStorage
    """
    import optuna

    kind = str(st.storage)
    folder.mkdir(parents=True, exist_ok=True)
    if kind == "sqlite":
        return f"sqlite:///{(folder / 'study.db').resolve()}"
    if kind == "journal":
        from optuna.storages.journal import JournalFileBackend

        return optuna.storages.JournalStorage(JournalFileBackend(str(folder / "study.journal")))
    if "://" in kind:
        return kind
    raise ConfigError(f"study.storage must be sqlite, journal or a storage URL, got {kind!r}.")


def make_sampler(st: DictConfig, seed: int):
    """The Optuna sampler of a study config.

    Parameters
    ----------
    st : DictConfig
        The study config.
    seed : int
        Sampler seed.

    Returns
    -------
    optuna.samplers.BaseSampler
    """
    import optuna

    name = str(st.sampler)
    n0 = num(st, "n_startup_trials", int)
    if name == "tpe":
        return optuna.samplers.TPESampler(seed=seed, n_startup_trials=n0, multivariate=True)
    if name == "cmaes":
        return optuna.samplers.CmaEsSampler(
            seed=seed, n_startup_trials=n0, warn_independent_sampling=False
        )
    if name == "random":
        return optuna.samplers.RandomSampler(seed=seed)
    raise ConfigError(f"study.sampler must be one of {', '.join(SAMPLERS)}, got {name!r}.")


def make_pruner(st: DictConfig, multi: bool):
    """The Optuna pruner (none for two objectives: Optuna cannot prune those).

    Parameters
    ----------
    st : DictConfig
        The study config.
    multi : bool
        Two objectives.

    Returns
    -------
    optuna.pruners.BasePruner
    """
    import optuna

    name = str(st.pruner)
    if name not in PRUNERS:
        raise ConfigError(f"study.pruner must be one of {', '.join(PRUNERS)}, got {name!r}.")
    if name == "none" or multi:
        return optuna.pruners.NopPruner()
    return optuna.pruners.MedianPruner(
        n_startup_trials=5, n_warmup_steps=num(st, "pruner_warmup_steps", int)
    )


def _needed_history(cfg: DictConfig, params: list[Param]) -> float:
    """History covering the longest window of the space and the threshold calibration."""
    from workbench.data import DT

    wmax = max([float(cfg.model.window)] + [p.high for p in params if p.key == "model.window"])
    f = cfg.filter
    need = wmax * DT + float(f.calibration_s) + float(f.horizon_s) + 1.0
    return max(float(cfg.case.history_s), float(cfg.model.get("min_history_s", 0.0)), need)


def run_study(cfg: DictConfig) -> dict:
    """Run (or continue) the configured study in this worker, then evaluate and export.

    Parameters
    ----------
    cfg : DictConfig
        The composed ``tune`` configuration.

    Returns
    -------
    dict
        The summary (best trial, held-out table, paths).
    """
    import optuna

    from workbench.data.cases import select_samples

    st = cfg.study
    if str(st.objective) not in OBJECTIVES:
        raise ConfigError(
            f"study.objective must be one of {', '.join(OBJECTIVES)}, got {st.objective!r}."
        )
    names = OBJECTIVES[str(st.objective)]
    multi = len(names) > 1
    if str(st.sampler) not in SAMPLERS:
        raise ConfigError(
            f"study.sampler must be one of {', '.join(SAMPLERS)}, got {st.sampler!r}."
        )
    make_pruner(st, multi)  # validates before anything is written
    space = OmegaConf.to_container(st.space, resolve=True) if st.get("space") else {}
    params = parse_space(space, cfg)  # type: ignore[arg-type]
    train = [s.sample for s in select_samples(_selection(st.train))]
    test = [s.sample for s in select_samples(_selection(st.test))]
    if set(train) & set(test):
        raise ConfigError("study.train and study.test share samples; the test must be held out.")
    chunk = num(st, "chunk", int)
    n_total = num(st, "n_trials", int)
    if chunk < 1 or n_total < 1:
        raise ConfigError("study.chunk and study.n_trials must be positive integers.")
    worker = num(cfg, "worker", int)
    base = with_values(cfg, {"case.history_s": _needed_history(cfg, params)})
    estimation_config_from_cfg(base)  # the defaults themselves must be valid
    folder, conf_out = study_paths(str(st.name))
    storage = make_storage(st, folder)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    warnings.filterwarnings("ignore", category=optuna.exceptions.ExperimentalWarning)
    # a distinct, recorded seed per worker and per (re)start: a restarted study must not
    # replay its first random trials
    probe = optuna.create_study(
        study_name=str(st.name),
        storage=storage,
        load_if_exists=True,
        directions=["minimize"] * len(names),
    )
    seed = num(st, "seed", int) + 1000 * worker + _n_finished(probe)
    study = optuna.create_study(
        study_name=str(st.name),
        storage=storage,
        load_if_exists=True,
        directions=["minimize"] * len(names),
        sampler=make_sampler(st, seed),
        pruner=make_pruner(st, multi),
    )
    spec = {
        "space": space,
        "objective": str(st.objective),
        "train": train,
        "test": test,
        "history_s": float(base.case.history_s),
    }
    old = study.user_attrs.get("spec")
    if old is not None and old != json.loads(json.dumps(spec)):
        raise ConfigError(
            f"study {st.name!r} exists with a different search space, objective or split; "
            "use another study.name (or delete its folder)."
        )
    study.set_user_attr("spec", spec)
    done = _n_finished(study)
    log.info(
        f"study {st.name!r} ({_storage_label(storage)}): {done} of {n_total} trials finished; "
        f"worker {worker}, sampler {st.sampler} (seed {seed}), train {len(train)} samples, "
        f"held-out {len(test)}"
    )

    def objective(trial):
        t0 = time.perf_counter()
        values = suggest(trial, params, base)
        trial.set_user_attr("overrides", overrides_string(values))
        trial.set_user_attr("worker", worker)
        trial.set_user_attr("sampler_seed", seed)

        def report(value, n_done):
            if multi:
                return
            trial.report(value, n_done)
            if trial.should_prune():
                trial.set_user_attr("pruned_after_samples", n_done)
                raise optuna.TrialPruned()

        try:
            m = evaluate(with_values(base, values), train, chunk, report)
        except optuna.TrialPruned:
            log.info(f"trial {trial.number}: pruned [{time.perf_counter() - t0:.1f} s]")
            raise
        except WorkbenchError as exc:
            trial.set_user_attr("error", str(exc))
            log.warning(f"trial {trial.number}: failed - {exc}")
            raise
        trial.set_user_attr("per_sample", m["per_sample"])
        trial.set_user_attr("refreshes", m["refreshes"])
        trial.set_user_attr("wall_s", m["wall_s"])
        if not math.isfinite(m["rmse"]):
            trial.set_user_attr("error", "the filter diverged (non-finite RMSE)")
            log.warning(f"trial {trial.number}: diverged")
            return tuple(float("nan") for _ in names) if multi else float("nan")
        vals = tuple(m[k] for k in names)
        log.info(
            f"trial {trial.number}: "
            + ", ".join(f"{k} {v:.4g}" for k, v in zip(names, vals, strict=True))
            + f" ({overrides_string(values, 4)}) [{m['wall_s']:.1f} s]"
        )
        return vals if multi else vals[0]

    from optuna.study import MaxTrialsCallback
    from optuna.trial import TrialState

    if done < n_total:
        study.optimize(
            objective,
            n_trials=None,
            timeout=None if st.get("timeout_s") is None else float(st.timeout_s),
            callbacks=[
                MaxTrialsCallback(
                    n_total, states=(TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
                )
            ],
            catch=(WorkbenchError,),
            gc_after_trial=False,
        )
    summary = held_out(study, params, base, train, test, chunk, names)
    paths = export(study, params, summary, folder, conf_out, base, names, bool(st.plots))
    summary["paths"] = {k: str(v) for k, v in paths.items()}
    from workbench.fsio import write_json_atomic

    write_json_atomic(summary, folder / "summary.json")
    return summary


def _selection(sel):
    return OmegaConf.to_container(sel) if not isinstance(sel, str | int) else sel


def _storage_label(storage) -> str:
    return storage if isinstance(storage, str) else "journal file"


def _n_finished(study) -> int:
    from optuna.trial import TrialState

    return len(
        study.get_trials(
            deepcopy=False, states=(TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
        )
    )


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
    """Evaluate the best trial and the default (paper) settings on the train and test samples.

    Cached in the study's user attributes (keyed by the best trial and the test samples), so
    a re-export does not recompute.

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
        Summary with ``heldout`` (mean RMSE per setting and split), the best trial, its
        settings and override string.
    """
    from optuna.trial import TrialState

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    complete = [t for t in complete if all(math.isfinite(v) for v in t.values)]
    out: dict = {
        "study": study.study_name,
        "n_trials": len(study.trials),
        "n_complete": len(complete),
        "objectives": list(names),
        "train": train,
        "test": test,
    }
    if not complete:
        log.warning("no completed trial yet: nothing to evaluate on the held-out samples")
        return out
    best = best_trial(study, names)
    tuned = _values_of(best, params, base)
    defaults = {
        p.key: p.default
        for p in params
        if not p.when or all(str(_get(base, k)) == str(v) for k, v in p.when.items())
    }
    cached = study.user_attrs.get("heldout")
    key = {"best": best.number, "test": test}
    if cached and cached.get("key") == key:
        table = cached["table"]
    else:
        log.info(
            f"held-out evaluation of trial {best.number} and of the defaults on {len(test)} samples"
        )
        table = {
            "tuned": {
                "train": best.user_attrs.get("per_sample", {}),
                "test": evaluate(with_values(base, tuned), test, chunk)["per_sample"],
            },
            "default": {
                "train": evaluate(with_values(base, defaults), train, chunk)["per_sample"],
                "test": evaluate(with_values(base, defaults), test, chunk)["per_sample"],
            },
        }
        study.set_user_attr("heldout", {"key": key, "table": table})
    out.update(
        {
            "best_trial": best.number,
            "best_values": dict(zip(names, best.values, strict=True)),
            "best_settings": tuned,
            "best_overrides": overrides_string(tuned),
            "default_settings": defaults,
            "heldout": {
                s: {sp: float(np.mean(list(v.values()))) for sp, v in d.items()}
                for s, d in table.items()
            },
            "heldout_per_sample": table,
        }
    )
    return out


def _values_of(trial, params, base) -> dict:
    by_name = {p.name: p for p in params}
    return {by_name[k].key: v for k, v in trial.params.items() if k in by_name}


def export(study, params, summary, folder: Path, conf_out: Path, base, names, plots: bool):
    """Write trials.nc, best_overrides.txt, the tuned configs and the figures.

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space.
    summary : dict
        :func:`held_out` result.
    folder : Path
        The study folder.
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<study>.yaml``).
    base : DictConfig
        The experiment config the trials started from.
    names : tuple of str
        Objective names.
    plots : bool
        Also save the figures.

    Returns
    -------
    dict
        Name to path of every file written.
    """
    import xarray as xr

    from workbench.fsio import write_netcdf_atomic, write_text_atomic
    from workbench.results import git_state, now_iso

    trials = study.get_trials(deepcopy=False)
    n = len(trials)
    num_ = np.array([t.number for t in trials])
    dv: dict = {
        "state": (
            "trial",
            np.array([t.state.name for t in trials]),
            {"long_name": "Optuna trial state"},
        ),
        "worker": (
            "trial",
            np.array([t.user_attrs.get("worker", -1) for t in trials]),
            {"long_name": "worker index"},
        ),
        "sampler_seed": (
            "trial",
            np.array([t.user_attrs.get("sampler_seed", -1) for t in trials]),
            {"long_name": "seed of the worker's sampler"},
        ),
        "overrides": (
            "trial",
            np.array([t.user_attrs.get("overrides", "") for t in trials]),
            {"long_name": "the trial's settings as Hydra overrides"},
        ),
        "error": (
            "trial",
            np.array([t.user_attrs.get("error", "") for t in trials]),
            {"long_name": "why a trial failed"},
        ),
        "wall_s": (
            "trial",
            np.array([t.user_attrs.get("wall_s", np.nan) for t in trials], float),
            {"units": "s", "long_name": "evaluation time"},
        ),
        "refreshes": (
            "trial",
            np.array([t.user_attrs.get("refreshes", np.nan) for t in trials], float),
            {"units": "1", "long_name": "model refreshes per sample (segment)"},
        ),
        "datetime_start": ("trial", np.array([str(t.datetime_start or "") for t in trials])),
        "datetime_complete": ("trial", np.array([str(t.datetime_complete or "") for t in trials])),
    }
    for j, name in enumerate(names):
        vals = [t.values[j] if t.values is not None else np.nan for t in trials]
        dv[f"objective_{name}"] = (
            "trial",
            np.array(vals, float),
            {"long_name": f"objective {j}: {name} (training samples)"},
        )
    for p in params:
        raw = [t.params.get(p.name) for t in trials]
        if p.type != "categorical" or all(isinstance(v, int | float) or v is None for v in raw):
            arr = np.array([np.nan if v is None else float(v) for v in raw])
        else:
            arr = np.array(["" if v is None else str(v) for v in raw])
        dv[f"param_{p.name}"] = (
            "trial",
            arr,
            {"long_name": f"{p.key} ({p.type})", "config_key": p.key},
        )
    train = summary["train"]
    per = np.full((n, len(train)), np.nan)
    for i, t in enumerate(trials):
        for j, s_ in enumerate(train):
            per[i, j] = t.user_attrs.get("per_sample", {}).get(s_, np.nan)
    dv["rmse_train_sample"] = (
        ("trial", "train_sample"),
        per,
        {"units": "1", "long_name": "overall RMSE per training sample"},
    )
    steps = sorted({k for t in trials for k in t.intermediate_values})
    inter = np.full((n, len(steps)), np.nan)
    for i, t in enumerate(trials):
        for j, k in enumerate(steps):
            inter[i, j] = t.intermediate_values.get(k, np.nan)
    dv["intermediate"] = (
        ("trial", "samples_done"),
        inter,
        {"units": "1", "long_name": "running mean RMSE after n samples"},
    )
    coords = {
        "trial": ("trial", num_),
        "train_sample": ("train_sample", train),
        "samples_done": ("samples_done", np.array(steps, int)),
    }
    if len(names) > 1 and summary.get("n_complete"):
        front = {t.number for t in study.best_trials}
        dv["pareto"] = (
            "trial",
            np.array([t.number in front for t in trials]),
            {"long_name": "on the Pareto front"},
        )
    if "heldout" in summary:
        table = summary["heldout_per_sample"]
        test = summary["test"]
        coords["setting"] = ("setting", ["default", "tuned"])
        coords["test_sample"] = ("test_sample", test)
        dv["heldout_rmse"] = (
            ("setting", "split"),
            np.array(
                [
                    [summary["heldout"][s][sp] for sp in ("train", "test")]
                    for s in ("default", "tuned")
                ]
            ),
            {"units": "1", "long_name": "mean overall RMSE (8 displacement channels)"},
        )
        coords["split"] = ("split", ["train", "test"])
        dv["heldout_rmse_test_sample"] = (
            ("setting", "test_sample"),
            np.array(
                [[table[s]["test"].get(x, np.nan) for x in test] for s in ("default", "tuned")]
            ),
            {"units": "1", "long_name": "overall RMSE per held-out sample"},
        )
    ds = xr.Dataset(dv, coords=coords)
    g = git_state()
    ds.attrs.update(
        {
            "title": f"Optuna study {study.study_name}",
            "Conventions": "CF-1.10",
            "study_name": study.study_name,
            "directions": json.dumps([d.name for d in study.directions]),
            "objectives": json.dumps(list(names)),
            "search_space": json.dumps([p.__dict__ for p in params], default=str),
            "summary": json.dumps(
                {k: v for k, v in summary.items() if k != "heldout_per_sample"}, default=str
            ),
            "exported_at": now_iso(),
            "git_commit": str(g["git_commit"]),
            "git_dirty": str(g["git_dirty"]),
            "config_yaml": OmegaConf.to_yaml(base),
        }
    )
    paths = {"trials": folder / "trials.nc"}
    write_netcdf_atomic(ds, paths["trials"])
    if "best_settings" in summary:
        tuned = with_values(base, summary["best_settings"])
        label = f"tuned_{study.study_name}"
        OmegaConf.update(tuned, "model.name", label, merge=False)
        # the study's history (long windows, threshold calibration) travels with the model
        hist = max(float(tuned.case.history_s), float(tuned.model.get("min_history_s", 0)))
        OmegaConf.update(tuned, "model.min_history_s", hist, merge=False)
        for group in ("filter", "model"):
            path = conf_out / group / f"{label}.yaml"
            text = (
                f"# Tuned by `python -m workbench.tune` (study {study.study_name}, trial "
                f"{summary['best_trial']}, {now_iso()}); use filter={label} model={label}.\n"
                f"# Held-out RMSE: tuned {summary['heldout']['tuned']['test']:.4f}, default "
                f"{summary['heldout']['default']['test']:.4f}.\n" + OmegaConf.to_yaml(tuned[group])
            )
            write_text_atomic(path, text)
            paths[f"tuned_{group}"] = path
        paths["overrides"] = folder / "best_overrides.txt"
        write_text_atomic(paths["overrides"], summary["best_overrides"] + "\n")
    if plots:
        paths.update(save_plots(study, folder / "plots", names))
    return paths


def save_plots(study, folder: Path, names) -> dict[str, Path]:
    """Optuna's matplotlib figures of the study as PNG (those the trials allow).

    Parameters
    ----------
    study : optuna.Study
        The study.
    folder : Path
        Where the PNGs go.
    names : tuple of str
        Objective names.

    Returns
    -------
    dict
        ``plot_<name>`` to path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna.visualization.matplotlib as vm
    from optuna.trial import TrialState

    folder.mkdir(parents=True, exist_ok=True)
    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    out: dict[str, Path] = {}
    if len(complete) < 2:
        return out
    multi = len(names) > 1
    target = (lambda t: t.values[0]) if multi else None
    plots = {
        "history": lambda: vm.plot_optimization_history(study, target=target, target_name=names[0]),
        "importances": lambda: vm.plot_param_importances(
            study, target=target, target_name=names[0]
        ),
        "parallel": lambda: vm.plot_parallel_coordinate(  # the 5 most important: readable
            study,
            params=_top_params(study, 5, numeric_only=False),
            target=target,
            target_name=names[0],
        ),
        "contour": lambda: vm.plot_contour(
            study, params=_top_params(study, 2), target=target, target_name=names[0]
        ),
    }
    if not multi:
        plots["intermediate"] = lambda: vm.plot_intermediate_values(study)
    else:
        plots["pareto"] = lambda: vm.plot_pareto_front(study, target_names=list(names))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, make in plots.items():
            try:
                ax = make()
            except (ValueError, RuntimeError, ZeroDivisionError) as exc:
                log.warning(f"plot {name} skipped: {exc}")
                continue
            fig = ax.figure if hasattr(ax, "figure") else np.asarray(ax).ravel()[0].figure
            if name == "intermediate" and len(study.trials) > 12 and ax.get_legend():
                ax.get_legend().remove()  # one entry per trial: unreadable beyond a dozen
                ax.set_title(f"Intermediate values of {len(study.trials)} trials (pruning)")
                ax.set_xlabel("training samples evaluated")
                ax.set_ylabel("mean overall RMSE so far (normalized)")
            fig.set_size_inches(9, 6) if name != "contour" else fig.set_size_inches(8, 7)
            fig.tight_layout()
            path = folder / f"{name}.png"
            fig.savefig(path, dpi=110)
            plt.close(fig)
            out[f"plot_{name}"] = path
    return out


def _top_params(study, k: int, numeric_only: bool = True) -> list[str]:
    """The ``k`` most important (numeric) parameters (fANOVA; contour and parallel plots)."""
    import optuna

    numeric = {
        name
        for t in study.trials
        for name, v in t.params.items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    }
    try:
        target = (lambda t: t.values[0]) if len(study.directions) > 1 else None
        ranked = list(optuna.importance.get_param_importances(study, target=target))
    except (ValueError, RuntimeError):
        ranked = sorted(numeric)
    if not numeric_only:
        return ranked[:k]
    return [n for n in ranked if n in numeric][:k]


def print_summary(summary: dict) -> None:
    """The held-out table and the best settings."""
    from rich.table import Table

    from workbench.cli import console

    con = console()
    if "heldout" not in summary:
        con.print(f"study {summary['study']}: no completed trial.")
        return
    tab = Table(
        title=f"study {summary['study']}: mean overall RMSE (8 displacement channels), "
        f"{summary['n_complete']} of {summary['n_trials']} trials complete"
    )
    for c in (
        "settings",
        f"train ({len(summary['train'])} samples)",
        f"held-out ({len(summary['test'])} samples)",
    ):
        tab.add_column(c, justify="left" if c == "settings" else "right")
    for s in ("default", "tuned"):
        h = summary["heldout"][s]
        label = "defaults (paper)" if s == "default" else f"best trial {summary['best_trial']}"
        tab.add_row(label, f"{h['train']:.4f}", f"{h['test']:.4f}")
    con.print(tab)
    con.print(f"best settings: {summary['best_overrides']}")
    for k, v in summary.get("paths", {}).items():
        con.print(f"  {k}: {v}")


@hydra.main(config_path=conf_dir(), config_name="tune", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        summary = run_study(cfg)
    except WorkbenchError as exc:
        if HydraConfig.get().mode == RunMode.MULTIRUN:
            log.error(f"worker {cfg.get('worker')} failed: {exc}")
            _FAILED.append("user")
            return
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    print_summary(summary)


_FAILED: list[str] = []


def main() -> int:
    """Entry point of ``python -m workbench.tune`` (exit 2 with one sentence on bad input)."""
    return run_hydra_app(_hydra_main, lambda: list(_FAILED))


if __name__ == "__main__":
    sys.exit(main())
