"""``python -m workbench.tune``: Optuna studies of the filter settings (the edge layer).

Optuna (5.x) is driven from a Hydra entry point (:mod:`workbench.tune.__main__`), not through
the hydra-optuna-sweeper plugin (whose release pins optuna < 3 and breaks with SQLite storage).
``conf/tune.yaml`` holds the experiment groups the trials start from and ``conf/study/`` the
studies: search space, sampler (TPE default, CMA-ES, random), pruner, objective, number of
trials, storage, and the train/test split.

Protocol (honest objective): every trial is scored on the *training* samples only (default:
segments A and B of every DLC, 16 samples), the mean overall RMSE over the 8 displacement
channels of the primary filter, in chunks of ``study.chunk`` samples with an intermediate value
after each (median pruning). The best trial and the paper's default settings are then
evaluated on the *held-out* samples (segments C and D); both numbers are stored and printed.
Trials run the primary filter only (no side-by-side variants, no smoother, no physics baseline,
no diagnostics) — the quantity tuned is exactly the reported one. The defaults are the study's
trial 0, and a tuned config is exported only if the best trial beats them on the training
objective.

Modules, in the order a study uses them:

- :mod:`~workbench.tune.space` — the search space (:class:`Param`, :func:`parse_space`,
  :func:`suggest`), settings as config values and Hydra overrides, the defaults;
- :mod:`~workbench.tune.plan` — the checked study config (:class:`Plan`, :func:`plan_study`);
- :mod:`~workbench.tune.storage` — the study folder, SQLite and journal storage (the creation
  race, a dead writer's partial line), storage faults in one sentence;
- :mod:`~workbench.tune.sampler` — the samplers, re-seeded per trial (:class:`TrialSeededSampler`);
- :mod:`~workbench.tune.resume` — abandoned trials, their owners, the trials that count, the
  defaults trial (reproducible resume);
- :mod:`~workbench.tune.study` — the objective (:func:`~workbench.tune.study.evaluate`), the
  trials of this worker, the held-out evaluation, :func:`run_study`;
- :mod:`~workbench.tune.export` — ``trials.nc``, the tuned configs, figures, the summary;
- :mod:`workbench.tune.__main__` — the command line (exit codes 2 and 130).

The names below are re-exported for convenience; every function looks the others up in its
own module, so a test patches (or a fault hook names) it there, e.g.
``workbench.tune.study.evaluate``, ``workbench.tune.storage.open_rdb``.
"""

from workbench.tune.plan import Plan, plan_study
from workbench.tune.resume import is_abandoned, owner_alive, reclaim_abandoned, this_owner
from workbench.tune.sampler import TrialSeededSampler, trial_seed
from workbench.tune.space import Param, overrides_string, parse_space, suggest, with_values
from workbench.tune.storage import make_storage, storage_fault, storage_faults
from workbench.tune.study import held_out, run_study

__all__ = [
    "Param",
    "Plan",
    "TrialSeededSampler",
    "held_out",
    "is_abandoned",
    "make_storage",
    "overrides_string",
    "owner_alive",
    "parse_space",
    "plan_study",
    "reclaim_abandoned",
    "run_study",
    "storage_fault",
    "storage_faults",
    "suggest",
    "this_owner",
    "trial_seed",
    "with_values",
]
