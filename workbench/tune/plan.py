"""The checked study config (:class:`Plan`): everything a worker needs, before anything is written.

:func:`plan_study` checks the objective, sampler, pruner, storage, search space, the train/test
split (the test must be held out), the trial counts, seed and worker, and the defaults
themselves; a bad setting is one :class:`~workbench.errors.ConfigError` sentence. ``study.name``
(and ``worker``) must be plain names: they become folder names, checked before Hydra creates
its log folder.
"""

from __future__ import annotations

from dataclasses import dataclass

import optuna
from omegaconf import DictConfig, OmegaConf

from workbench.config import activate_catalogue, check_keys, estimation_config_from_cfg, num
from workbench.config.schema import GROUPS
from workbench.errors import ConfigError
from workbench.fsio import safe_name
from workbench.tune.sampler import SAMPLERS
from workbench.tune.space import Param, parse_space, with_values
from workbench.tune.storage import storage_kind

OBJECTIVES = {
    "rmse": ("rmse",),
    "rmse+refresh": ("rmse", "refreshes"),
    "rmse+time": ("rmse", "wall_s"),
}
PRUNERS = ("median", "none")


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


@dataclass(frozen=True)
class Plan:
    """A checked study config: everything a worker needs, validated before anything is written.

    Attributes
    ----------
    name : str
        Study name (a plain name).
    st : DictConfig
        The study config.
    names : tuple of str
        Objective names.
    space : dict
        The search space as configured (recorded in the study).
    params : list of Param
        The parsed search space.
    train, test : list of str
        Training and held-out samples.
    chunk, n_total, worker, seed : int
        Samples per batch, total trials, worker index, study seed.
    base : DictConfig
        The experiment config the trials start from.
    """

    name: str
    st: DictConfig
    names: tuple
    space: dict
    params: list
    train: list
    test: list
    chunk: int
    n_total: int
    worker: int
    seed: int
    base: DictConfig

    @property
    def multi(self) -> bool:
        """Two objectives."""
        return len(self.names) > 1

    @property
    def spec(self) -> dict:
        """What a resumed study must share with the stored one."""
        from workbench.data.cache import key_hash
        from workbench.results.store import data_fingerprint

        d = OmegaConf.to_container(self.base, resolve=True)
        science = {k: v for k, v in d.items() if k not in _NOT_SCIENCE}  # type: ignore[union-attr]
        files = data_fingerprint(science)  # OpenFAST files and case file: by content
        return {
            **({"data": key_hash(files)} if files else {}),
            "space": self.space,
            "objective": str(self.st.objective),
            "train": self.train,
            "test": self.test,
            "history_s": float(self.base.case.history_s),
            "base": key_hash(science),  # data, sensors, model, filter: what trials start from
            "seed": self.seed,
            "sampler": str(self.st.sampler),
        }


#: Keys of the tune config that do not define what the trials compute (the study's own
#: bookkeeping; the number of trials may grow on resume).
_NOT_SCIENCE = ("study", "worker", "hydra", "save", "resume", "sweep_name", "series")


#: The top-level keys of conf/tune.yaml: the data, the experiment groups, the study, the worker.
TUNE_KEYS = ("data", *GROUPS, "study", "worker")

#: The keys of the ``study`` group (conf/study/default.yaml).
STUDY_KEYS = (
    "name",
    "objective",
    "n_trials",
    "timeout_s",
    "seed",
    "sampler",
    "n_startup_trials",
    "pruner",
    "pruner_warmup_steps",
    "storage",
    "train",
    "test",
    "chunk",
    "plots",
    "space",
)


def plan_study(cfg: DictConfig) -> Plan:
    """Check the ``tune`` configuration (one sentence for the first bad setting).

    Parameters
    ----------
    cfg : DictConfig
        The composed ``tune`` configuration.

    Returns
    -------
    Plan

    Raises
    ------
    ConfigError
        A bad setting; nothing has been written.
    """
    from workbench.data.cases import select_samples

    check_keys(cfg, "", TUNE_KEYS)
    check_keys(cfg.study, "study", STUDY_KEYS)
    activate_catalogue(cfg.data)  # your own runs' labels and groups resolve in train/test
    st = cfg.study
    name = safe_name(st.name, "study.name")
    if str(st.objective) not in OBJECTIVES:
        raise ConfigError(
            f"study.objective must be one of {', '.join(OBJECTIVES)}, got {st.objective!r}."
        )
    names = OBJECTIVES[str(st.objective)]
    if str(st.sampler) not in SAMPLERS:
        raise ConfigError(
            f"study.sampler must be one of {', '.join(SAMPLERS)}, got {st.sampler!r}."
        )
    make_pruner(st, len(names) > 1)
    storage_kind(st)
    space = OmegaConf.to_container(st.space, resolve=True) if st.get("space") else {}
    params = parse_space(space, cfg)  # type: ignore[arg-type]
    train = [s.sample for s in select_samples(_selection(st.train))]
    test = [s.sample for s in select_samples(_selection(st.test))]
    if set(train) & set(test):
        raise ConfigError("study.train and study.test share samples; the test must be held out.")
    chunk, n_total = num(st, "chunk", int), num(st, "n_trials", int)
    if chunk < 1 or n_total < 1:
        raise ConfigError("study.chunk and study.n_trials must be positive integers.")
    seed, worker = num(st, "seed", int), num(cfg, "worker", int)
    if seed < 0 or worker < 0:
        raise ConfigError(f"study.seed and worker must be >= 0, got {seed} and {worker}.")
    base = with_values(cfg, {"case.history_s": _needed_history(cfg, params)})
    estimation_config_from_cfg(base)  # the defaults themselves must be valid
    return Plan(name, st, names, space, params, train, test, chunk, n_total, worker, seed, base)  # type: ignore[arg-type]


def _selection(sel):
    return OmegaConf.to_container(sel) if not isinstance(sel, str | int) else sel
