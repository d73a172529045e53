"""The samplers of a study, re-seeded before every trial from its position.

:func:`make_sampler` builds the configured Optuna sampler (TPE by default, CMA-ES, random);
:class:`TrialSeededSampler` wraps it and re-seeds it before every trial with
:func:`trial_seed` of (``study.seed``, ``worker``, the trial's position), so a resumed study
proposes what the uninterrupted one did (:mod:`workbench.tune.resume`).
"""

from __future__ import annotations

import copy

import numpy as np
import optuna
from omegaconf import DictConfig

from workbench.config import num
from workbench.errors import ConfigError
from workbench.tune.resume import trial_ordinal

SAMPLERS = ("tpe", "cmaes", "random")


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


def trial_seed(seed: int, worker: int, ordinal: int) -> int:
    """The sampler seed of the trial at position ``ordinal`` of a worker (a 32-bit integer).

    Parameters
    ----------
    seed : int
        The study seed (``study.seed``).
    worker : int
        The worker index.
    ordinal : int
        The trial's position among the trials that count
        (:func:`~workbench.tune.resume.trial_ordinal`).

    Returns
    -------
    int
        A seed drawn from ``numpy.random.SeedSequence([seed, worker, ordinal])``.
    """
    return int(np.random.SeedSequence([seed, worker, ordinal]).generate_state(1)[0])


def reseed(sampler, seed: int) -> int:
    """Seed every random state of a sampler and of the samplers inside it.

    Parameters
    ----------
    sampler : optuna.samplers.BaseSampler
        TPE, CMA-ES or random sampler (their random states: ``_rng``, ``_cma_rng``, and the
        inner random sampler of the start-up trials).
    seed : int
        The seed.

    Returns
    -------
    int
        How many random states were seeded.

    Raises
    ------
    RuntimeError
        None was found (Optuna's samplers changed: resumes would not be reproducible).
    """
    n = _reseed_states(sampler, seed)
    if not n:
        raise RuntimeError(f"cannot re-seed the {type(sampler).__name__}: no random state found")
    return n


def _reseed_states(sampler, seed: int) -> int:
    from optuna.samplers import BaseSampler
    from optuna.samplers._lazy_random_state import LazyRandomState

    n = 0
    for value in vars(sampler).values():
        if isinstance(value, LazyRandomState):
            value.rng.seed(seed)
            n += 1
        elif isinstance(value, np.random.RandomState):
            value.seed(seed)
            n += 1
        elif isinstance(value, BaseSampler):
            n += _reseed_states(value, seed)
    return n


class TrialSeededSampler(optuna.samplers.BaseSampler):
    """A sampler re-seeded before every trial from the study seed, the worker and the position.

    A trial's *position* (``ordinal``) is the number of trials before it that count, the
    abandoned ones left out (:func:`~workbench.tune.resume.is_abandoned`). The wrapped sampler
    is seeded with :func:`trial_seed` of it, so a study resumed after a kill proposes, position
    for position, what the uninterrupted study proposed. CMA-ES also mixes the trial number
    into its seed: it sees the trial numbered by its position. TPE sees the real number (it
    tells the trial apart from the other running ones by it, its "constant liar"). Before
    anything is sampled the trial records its owner process
    (:func:`~workbench.tune.resume.owner_alive` uses it on resume), the worker, its position
    and its seed.

    Parameters
    ----------
    inner : optuna.samplers.BaseSampler
        The sampler of the study config (:func:`make_sampler`).
    seed : int
        The study seed.
    worker : int
        The worker index.
    owner : dict
        This process (:func:`~workbench.tune.resume.this_owner`).
    """

    def __init__(self, inner, seed: int, worker: int, owner: dict) -> None:
        self.inner, self.seed, self.worker, self.owner = inner, seed, worker, owner
        self._renumber = isinstance(inner, optuna.samplers.CmaEsSampler)
        self._ordinal: dict[int, int] = {}

    def _view(self, trial):
        n = self._ordinal.get(trial._trial_id)
        if not self._renumber or n is None or n == trial.number:
            return trial
        view = copy.copy(trial)
        view.number = n
        return view

    def before_trial(self, study, trial) -> None:
        """Re-seed the sampler for this trial's position and record the trial's owner.

        Parameters
        ----------
        study : optuna.Study
            The study.
        trial : optuna.trial.FrozenTrial
            The trial about to be sampled; its ``owner``, ``worker``, ``ordinal`` and
            ``sampler_seed`` user attributes are stored.
        """
        n = trial_ordinal(study, trial.number)
        s = trial_seed(self.seed, self.worker, n)
        self._ordinal[trial._trial_id] = n
        reseed(self.inner, s)
        attrs = {"owner": self.owner, "worker": self.worker, "ordinal": n, "sampler_seed": s}
        for key, value in attrs.items():
            study._storage.set_trial_user_attr(trial._trial_id, key, value)
        self.inner.before_trial(study, self._view(trial))

    def infer_relative_search_space(self, study, trial):
        """The wrapped sampler's relative search space.

        Parameters
        ----------
        study : optuna.Study
            The study.
        trial : optuna.trial.FrozenTrial
            The trial (numbered by its position for CMA-ES).

        Returns
        -------
        dict
            Parameter name to ``optuna.distributions.BaseDistribution``.
        """
        return self.inner.infer_relative_search_space(study, self._view(trial))

    def sample_relative(self, study, trial, search_space):
        """The wrapped sampler's relative sample (the trial numbered by its position).

        Parameters
        ----------
        study : optuna.Study
            The study.
        trial : optuna.trial.FrozenTrial
            The trial.
        search_space : dict
            Parameter name to distribution (:meth:`infer_relative_search_space`).

        Returns
        -------
        dict
            Parameter name to sampled value.
        """
        return self.inner.sample_relative(study, self._view(trial), search_space)

    def sample_independent(self, study, trial, param_name, param_distribution):
        """The wrapped sampler's independent sample (the trial numbered by its position).

        Parameters
        ----------
        study : optuna.Study
            The study.
        trial : optuna.trial.FrozenTrial
            The trial.
        param_name : str
            The parameter sampled.
        param_distribution : optuna.distributions.BaseDistribution
            Its distribution.

        Returns
        -------
        object
            The sampled value.
        """
        return self.inner.sample_independent(
            study, self._view(trial), param_name, param_distribution
        )

    def after_trial(self, study, trial, state, values) -> None:
        """The wrapped sampler's bookkeeping after a trial.

        Parameters
        ----------
        study : optuna.Study
            The study.
        trial : optuna.trial.FrozenTrial
            The finished trial.
        state : optuna.trial.TrialState
            Its final state.
        values : sequence of float or None
            Its objective values (None unless it completed).
        """
        self.inner.after_trial(study, self._view(trial), state, values)
        self._ordinal.pop(trial._trial_id, None)

    def reseed_rng(self) -> None:
        """Re-seed the wrapped sampler at random (Optuna calls it in forked workers)."""
        self.inner.reseed_rng()
