"""Resuming a study: abandoned trials, their owners, the trials that count, the defaults trial.

Reproducible resume: the sampler is re-seeded before every trial from (``study.seed``,
``worker``, the trial's *position*), the position being the number of earlier trials that
count (:func:`trial_ordinal`, :class:`~workbench.tune.sampler.TrialSeededSampler`). With the
history of completed trials the same, the trial at a position gets the same parameters in a
resumed study as in an uninterrupted one. A trial is *abandoned* when it was stopped from
outside: it failed without the objective's verdict (an ``error`` attribute: a refused setting
or a diverged filter). That is a trial left RUNNING by a dead process (failed on resume),
Ctrl-C, a storage fault. Abandoned trials stay in the study and in ``trials.nc`` (FAIL, with
the reason) but do not count, and their position runs again: sampled again (same seed, same
history, same parameters), or enqueued again when its parameters were given (the defaults,
:func:`requeue_fixed`). For one worker, a study stopped any number of times and resumed
therefore has, position by position, the trials of the uninterrupted study: the same states,
parameters, objective values, per-sample RMSE and intermediate values; trial numbers shift by
the abandoned trials. Several workers interleave by timing, so their studies are not
reproducible, only each trial's seed is. ``study.n_trials`` is the *total*: a stopped study
started again continues until that many trials count.

Owners: every trial records its process (host, pid, start time, :func:`this_owner`). On
start, a RUNNING trial whose owner process on this host is gone (or is a zombie, or whose pid
now belongs to a later process) is failed as abandoned (:func:`reclaim_abandoned`); a live
owner's trial (another worker) is left alone, and so is one owned by another host (with a
warning: resume there). A RUNNING trial without an owner (begun by an older version) is failed
once it is older than :data:`UNOWNED_GRACE_S`.

The defaults are trial 0: the process that creates a study enqueues the configured (paper's)
settings as its first trial (:func:`enqueue_defaults`), so their training score comes from the
study itself (a study begun without them gets them as its next trial; defaults outside the
search space are evaluated beside the study instead).
"""

from __future__ import annotations

import logging
import math
import os
import socket
from pathlib import Path

import optuna
from omegaconf import DictConfig

from workbench.fsio import pid_exists
from workbench.tune.space import Param, default_params

log = logging.getLogger("workbench")


def is_abandoned(trial) -> bool:
    """Whether a trial was abandoned: failed without a verdict of the objective.

    The objective fails a trial only with an ``error`` attribute (a setting the filter refuses,
    or a diverged filter); every other failed trial was stopped from outside (a kill noticed on
    resume, Ctrl-C, a storage fault) and does not count: its position is sampled again.
    """
    from optuna.trial import TrialState

    return trial.state == TrialState.FAIL and "error" not in trial.user_attrs


def trial_ordinal(study, number: int) -> int:
    """The position of trial ``number``: trials numbered below it that are not abandoned.

    Parameters
    ----------
    study : optuna.Study
        The study.
    number : int
        The trial number.

    Returns
    -------
    int
        How many trials numbered below ``number`` count (:func:`is_abandoned` left out).
    """
    return sum(
        1 for t in study.get_trials(deepcopy=False) if t.number < number and not is_abandoned(t)
    )


def n_counted(study) -> int:
    """Trials that count towards ``study.n_trials``: complete, pruned, failed by the objective."""
    from optuna.trial import TrialState

    done = (TrialState.COMPLETE, TrialState.PRUNED, TrialState.FAIL)
    return sum(1 for t in study.get_trials(deepcopy=False, states=done) if not is_abandoned(t))


def _proc_stat(pid: int) -> tuple[str, str] | None:
    """State and start time (clock ticks since boot) of a process, from ``/proc``."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rfind(")") + 2 :].split()
    return (fields[0], fields[19]) if len(fields) > 19 else None


def this_owner() -> dict:
    """The owner record of this process: host, pid and start time (tells a reused pid apart)."""
    from workbench.results import now_iso

    stat = _proc_stat(os.getpid())
    return {
        "host": socket.gethostname(),
        "pid": os.getpid(),
        "started": stat[1] if stat else None,
        "since": now_iso(),
    }


def owner_alive(owner: dict) -> bool | None:
    """Whether a trial's owner process is alive (None: it runs on another host, unknown).

    Parameters
    ----------
    owner : dict
        :func:`this_owner` of the process that ran the trial.

    Returns
    -------
    bool or None
        False for a process that has exited, is a zombie, or whose pid now belongs to a process
        started at another time.
    """
    if owner.get("host") != socket.gethostname():
        return None
    pid = int(owner.get("pid") or -1)
    if pid <= 0:
        return False
    if Path("/proc/self/stat").exists():
        stat = _proc_stat(pid)
        if stat is None or stat[0] in ("Z", "X"):
            return False
        return owner.get("started") in (None, stat[1])
    return pid_exists(pid)


def abandon(study, trial, reason: str) -> bool:
    """Mark a RUNNING trial FAIL as abandoned (False if another process finished it first).

    Parameters
    ----------
    study : optuna.Study
        The study.
    trial : optuna.trial.FrozenTrial
        The RUNNING trial.
    reason : str
        Why it stopped, stored as its ``abandoned`` user attribute.

    Returns
    -------
    bool
        Whether this call failed the trial.
    """
    from optuna.trial import TrialState

    storage = study._storage
    try:
        storage.set_trial_user_attr(trial._trial_id, "abandoned", reason)
        storage.set_trial_state_values(trial._trial_id, TrialState.FAIL)
    except optuna.exceptions.UpdateFinishedTrialError:
        return False
    log.warning(f"trial {trial.number}: marked failed ({reason}); its position is run again")
    return True


#: A RUNNING trial without an owner (a study begun by an older version, or a trial created
#: this instant by another worker) is taken as abandoned once it is this old.
UNOWNED_GRACE_S = 120.0


def reclaim_abandoned(study) -> list[int]:
    """Fail the RUNNING trials whose owner process is dead (on this host).

    A trial of a live process (another worker) is left alone, and so is one owned by a process
    on another host, with a warning: that host must resume it.

    Parameters
    ----------
    study : optuna.Study
        The study.

    Returns
    -------
    list of int
        Numbers of the trials marked failed.
    """
    from datetime import datetime

    from optuna.trial import TrialState

    out = []
    for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
        owner = t.user_attrs.get("owner")
        if owner is None:
            start = t.datetime_start
            age = (datetime.now(start.tzinfo) - start).total_seconds() if start else 1e9
            alive = age < UNOWNED_GRACE_S
        else:
            alive = owner_alive(owner)
        if alive is None:
            log.warning(
                f"trial {t.number} runs on host {owner.get('host')} (pid {owner.get('pid')}): "
                "left as it is; resume the study on that host if its process has died"
            )
        elif not alive:
            who = f"pid {owner.get('pid')}" if owner else "no owner recorded"
            if abandon(study, t, f"its process died ({who})"):
                out.append(t.number)
    return out


def release_own(study, owner: dict, reason: str) -> None:
    """Best effort: mark this process's RUNNING trials abandoned (Ctrl-C, a storage fault).

    Failures of the storage are swallowed (it may be what failed): a resume reclaims the trial.

    Parameters
    ----------
    study : optuna.Study
        The study.
    owner : dict
        This process (:func:`this_owner`); only trials it owns are marked.
    reason : str
        Why they stopped (their ``abandoned`` user attribute).
    """
    from optuna.trial import TrialState

    try:
        for t in study.get_trials(deepcopy=False, states=(TrialState.RUNNING,)):
            if _same_owner(t.user_attrs.get("owner"), owner):
                abandon(study, t, reason)
    except Exception:  # noqa: BLE001 - the storage may be what failed; a resume reclaims it
        log.debug("could not mark the interrupted trial; a resume will", exc_info=True)


def _same_owner(a: dict | None, b: dict) -> bool:
    return bool(a) and all(a.get(k) == b.get(k) for k in ("host", "pid", "started"))


def requeue_fixed(study) -> int:
    """Enqueue again the given parameters (the defaults) of abandoned trials not yet re-run.

    A sampled trial needs nothing: its position is sampled again with the same seed and the
    same history, so it gets the same parameters. A trial whose parameters were given (the
    defaults trial) would not, so they are enqueued again (with its user attributes).

    Returns
    -------
    int
        Trials enqueued.
    """
    trials = study.get_trials(deepcopy=False)
    n = 0
    for t in trials:
        fixed = t.system_attrs.get("fixed_params")
        if not fixed or not is_abandoned(t):
            continue
        if any(u.number > t.number and u.system_attrs.get("fixed_params") == fixed for u in trials):
            continue
        attrs = {k: t.user_attrs[k] for k in ("defaults",) if k in t.user_attrs}
        study.enqueue_trial(fixed, user_attrs=attrs)
        n += 1
    return n


def enqueue_defaults(study, params: list[Param], base: DictConfig, created: bool) -> bool:
    """Enqueue the defaults as the study's first trial (a new study, or one without them).

    Only the process that created the study enqueues them into a new study (two processes
    starting it together do not both); a study begun before the defaults were a trial gets them
    as its next trial.

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space (:func:`default_params` of it are enqueued).
    base : DictConfig
        The experiment config (the conditions of conditional parameters).
    created : bool
        Whether this process created the study (:func:`~workbench.tune.study.open_study`).

    Returns
    -------
    bool
        Whether they were enqueued.
    """
    fixed = default_params(params, base)
    if fixed is None:
        return False
    trials = study.get_trials(deepcopy=False)
    if not created and (
        not trials or any(t.user_attrs.get("defaults") or t.params == fixed for t in trials)
    ):
        return False
    study.enqueue_trial(fixed, user_attrs={"defaults": True})
    return True


def defaults_trial(study):
    """The completed trial of the default settings, if any (finite objective values)."""
    from optuna.trial import TrialState

    for t in study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,)):
        if t.user_attrs.get("defaults") and all(math.isfinite(v) for v in t.values):
            return t
    return None
