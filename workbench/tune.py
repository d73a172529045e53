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

Storage: an SQLite file (``experiments/studies/<name>/study.db``) by default;
``study.n_trials`` is the *total*: a stopped study started again continues until that many
trials count (abandoned trials, below, do not). ``study.storage=journal`` uses an Optuna
journal file, safe for several worker processes on one study::

    python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib

``study.name`` (and ``worker``) must be plain names: they become folder names, checked before
Hydra creates its log folder.

The defaults are trial 0: the process that creates a study enqueues the configured (paper's)
settings as its first trial, so their training score comes from the study itself (a study
begun without them gets them as its next trial; defaults outside the search space are
evaluated beside the study instead). A tuned config is exported only if the best trial beats
the defaults on the training objective (the RMSE; for two objectives the Pareto trial with the
lowest RMSE): otherwise the summary says so, no ``tuned_<name>.yaml`` or ``best_overrides.txt``
is written, and those an earlier run of the same study name wrote are removed (they would
present settings this study does not support; only files carrying this module's header go).

Reproducible resume: the sampler is re-seeded before every trial from (``study.seed``,
``worker``, the trial's *position*), the position being the number of earlier trials that
count (:class:`TrialSeededSampler`). With the history of completed trials the same, the
trial at a position gets the same parameters in a resumed study as in an uninterrupted one.
A trial is *abandoned* when it was stopped from outside: it failed without the objective's
verdict (an ``error`` attribute: a refused setting or a diverged filter). That is a trial left
RUNNING by a dead process (failed on resume), Ctrl-C, a storage fault. Abandoned trials stay in
the study and in ``trials.nc`` (FAIL, with the reason) but do not count, and their position
runs again: sampled again (same seed, same history, same parameters), or enqueued again when
its parameters were given (the defaults). For one worker, a study stopped any number of times
and resumed therefore has, position by position, the trials of the uninterrupted study: the
same states, parameters, objective values, per-sample RMSE and intermediate values; trial
numbers shift by the abandoned trials. Several workers interleave by timing, so their studies
are not reproducible, only each trial's seed is.

Owners: every trial records its process (host, pid, start time). On start, a RUNNING trial
whose owner process on this host is gone (or is a zombie, or whose pid now belongs to a later
process) is failed as abandoned; a live owner's trial (another worker) is left alone, and so is
one owned by another host (with a warning: resume there). A RUNNING trial without an owner
(begun by an older version) is failed once it is older than :data:`UNOWNED_GRACE_S`.

Faults: bad settings, a damaged or unreadable ``study.db`` or journal, a full disk or a
read-only folder (also as SQLite reports them) end the command with one sentence naming the
file and what to do, exit code 2. Ctrl-C ends it with one line and exit code 130, after its
running trial is marked abandoned. Two processes creating the same new SQLite study at once
both succeed (the schema creation race is retried; SQLite waits 30 s for a lock). Every file
written here is written atomically (``workbench.fsio``); ``study.db`` relies on SQLite's
transactions, the journal on appends of whole lines (a partial last line of a dead writer is
dropped under the journal's lock). After a failed append Optuna's journal lock file may stay
behind; Optuna removes it after its grace period (30 s) on the next run. ``trials.nc`` is
never read back, only rewritten.

Export (``experiments/studies/<name>/``): ``trials.nc`` (trial x parameters, metrics, states,
intermediate values, per-sample RMSE, positions, seeds, the abandoned reasons, and the
held-out table), ``best_overrides.txt`` (a command line), ``summary.json`` (with
``defaults_beaten`` and ``verdict``), the tuned configs ``experiments/studies/conf/filter/
tuned_<name>.yaml`` and ``.../model/tuned_<name>.yaml`` (``python -m workbench
filter=tuned_<name> model=tuned_<name>`` picks them up through the search path of
``conf/config.yaml``), and PNG figures (optimisation history, parameter importances, parallel
coordinates, contour, intermediate values; the Pareto front for two objectives).
"""

from __future__ import annotations

import copy
import json
import logging
import math
import os
import random
import socket
import sys
import time
import warnings
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from pathlib import Path

import hydra
import numpy as np
import optuna
from omegaconf import DictConfig, OmegaConf

from workbench.cli import INTERRUPTED
from workbench.config import (
    conf_dir,
    estimation_config_from_cfg,
    num,
    run_hydra_app,
    sensors_from_cfg,
    source_from_cfg,
)
from workbench.errors import ConfigError, StorageError, WorkbenchError, close_matches
from workbench.fsio import (
    atomic_write,
    ensure_dir,
    guarded,
    is_storage_fault,
    safe_name,
    storage_sentence,
    write_json_atomic,
    write_netcdf_atomic,
    write_text_atomic,
)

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
    """The study folder and the shared tuned-config folder (the name must be a plain name)."""
    from workbench.results import experiments_dir

    root = experiments_dir() / "studies"
    return root / safe_name(name, "study.name"), root / "conf"


def storage_kind(st: DictConfig) -> str:
    """The checked ``study.storage``: sqlite, journal or a storage URL."""
    kind = str(st.storage)
    if kind in ("sqlite", "journal") or "://" in kind:
        return kind
    raise ConfigError(f"study.storage must be sqlite, journal or a storage URL, got {kind!r}.")


def storage_where(st: DictConfig, folder: Path) -> str:
    """How the sentences of storage faults name the study's storage.

    Parameters
    ----------
    st : DictConfig
        The study config (``storage``: sqlite, journal or a URL).
    folder : Path
        The study folder (where ``study.db`` or ``study.journal`` lies).

    Returns
    -------
    str
        The storage as named in a sentence: ``the study database '<path>'``, ``the study
        journal '<path>'`` or ``the study storage '<url>'``.
    """
    kind = storage_kind(st)
    if kind == "sqlite":
        return f"the study database {str(folder / 'study.db')!r}"
    if kind == "journal":
        return f"the study journal {str(folder / 'study.journal')!r}"
    return f"the study storage {kind!r}"


def make_storage(st: DictConfig, folder: Path):
    """Open the Optuna storage of a study config (SQLite file by default, or a journal file).

    Parameters
    ----------
    st : DictConfig
        The study config (``storage``: sqlite, journal or a URL).
    folder : Path
        The study folder (created).

    Returns
    -------
    optuna.storages.RDBStorage or optuna.storages.JournalStorage

    Raises
    ------
    StorageError
        The folder or the file cannot be created, or the journal is damaged.
    """
    kind = storage_kind(st)
    ensure_dir(folder)
    if kind == "journal":
        return open_journal(folder / "study.journal")
    return open_rdb(f"sqlite:///{(folder / 'study.db').resolve()}" if kind == "sqlite" else kind)


def open_rdb(url: str, attempts: int = 8):
    """An RDB storage, safe when several processes create the same new database at once.

    Optuna creates the tables and stamps the schema version on first use; two processes doing
    that together make the slower one fail (a unique constraint or "table already exists").
    That race is retried with a short random backoff; SQLite connections wait up to 30 s for
    a lock held by another process instead of failing at once.

    Parameters
    ----------
    url : str
        SQLAlchemy URL.
    attempts : int
        Tries before the race is reported.

    Returns
    -------
    optuna.storages.RDBStorage
    """
    kwargs = {"connect_args": {"timeout": 30}} if url.startswith("sqlite") else {}
    for i in range(attempts):
        try:
            return optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
        except Exception as exc:
            if i == attempts - 1 or not _creation_race(exc):
                raise
            log.info("another process is creating the study storage: trying again")
            time.sleep(0.05 * 2**i * (1 + random.random()))
    raise AssertionError("unreachable")  # pragma: no cover


def _creation_race(exc: BaseException) -> bool:
    """Whether a storage failure is another process creating the same tables right now."""
    import sqlalchemy.exc

    for e in _chain(exc):
        if isinstance(e, sqlalchemy.exc.IntegrityError):
            return True
        text = str(e).lower()
        if isinstance(e, sqlalchemy.exc.OperationalError) and (
            "already exists" in text or "locked" in text
        ):
            return True
    return False


def _chain(exc: BaseException | None):
    """The exception and its causes, outermost first."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        yield exc
        exc = exc.__cause__ or exc.__context__


def open_journal(path: Path):
    """A journal storage on ``path``, refusing a damaged file in one sentence.

    Parameters
    ----------
    path : Path
        The journal file (created if missing).

    Returns
    -------
    optuna.storages.JournalStorage

    Raises
    ------
    StorageError
        The file cannot be created or read, or does not hold Optuna's log.
    """
    with guarded("open the study journal", path):
        backend = _journal_backend_class()(str(path))
        try:
            storage = optuna.storages.JournalStorage(backend)
        except (ValueError, KeyError, TypeError, AttributeError) as exc:
            raise StorageError(
                f"the study journal {str(path)!r} is damaged ({_first_line(exc)}); move it "
                "away or pass a new study.name."
            ) from exc
        trim_partial_tail(path)  # only once the rest reads as Optuna's log
    return storage


def _storage_cause(exc: BaseException) -> OSError | None:
    """The innermost full-disk or read-only fault in an exception's chain."""
    for e in reversed(list(_chain(exc))):
        if isinstance(e, OSError) and is_storage_fault(e):
            return e
    return None


def _journal_backend_class():
    """Optuna's journal file backend, stopping to write after its first failed write.

    When an append fails (full disk, read-only folder) Optuna's lock file may stay behind, and
    the next append of the same process (Optuna failing the trial) would wait for it, then try
    to remove it again and again. Every later append of this process fails at once with the
    first fault instead; the next run removes the stale lock after Optuna's grace period.
    """
    from optuna.storages.journal import JournalFileBackend

    class FailFastJournalBackend(JournalFileBackend):
        failed: OSError | None = None

        def append_logs(self, logs) -> None:
            if self.failed is not None:
                f = self.failed
                raise OSError(f.errno, f.strerror, f.filename)
            try:
                super().append_logs(logs)
            except Exception as exc:
                self.failed = _storage_cause(exc)
                raise

    return FailFastJournalBackend


def trim_partial_tail(path: Path) -> bool:
    """Drop a last journal line left without its newline by a writer that died mid-write.

    Optuna never reads such a line (it is not a complete log entry), but the next entry
    appended to it would make one damaged line of both. The check runs under the journal's
    own lock, so a live writer is never cut.

    Parameters
    ----------
    path : Path
        The journal file.

    Returns
    -------
    bool
        Whether a partial line was removed.

    Raises
    ------
    StorageError
        The file holds no complete line at all (it is not a journal).
    """
    from optuna.storages.journal import JournalFileSymlinkLock

    if not path.stat().st_size:
        return False
    lock = JournalFileSymlinkLock(str(path))
    lock.acquire()
    try:
        data = path.read_bytes()
        if data.endswith(b"\n"):
            return False
        keep = data.rfind(b"\n") + 1
        if not keep:
            raise StorageError(
                f"the study journal {str(path)!r} is damaged (not one complete entry); move "
                "it away or pass a new study.name."
            )
        os.truncate(path, keep)
    finally:
        lock.release()
    log.warning(f"{path}: removed a partial last entry ({len(data) - keep} bytes) of a dead writer")
    return True


#: SQLite messages (lower case) and what they mean for the study database, one clause each.
_DB_FAULTS = (
    ("disk is full", "cannot be written: the disk is full (no space left on the device)"),
    ("readonly database", "cannot be written: it or its folder is read-only"),
    ("read-only", "cannot be written: it or its folder is read-only"),
    ("unable to open database", "cannot be opened: its folder is missing or not writable"),
    ("not a database", "is damaged or not an Optuna study database"),
    ("malformed", "is damaged (truncated or overwritten)"),
    ("disk i/o error", "cannot be read or written (disk I/O error)"),
    ("locked", "stayed locked by another process for more than 30 s"),
    ("no longer compatible", "was written by an incompatible Optuna version"),
)
_DAMAGED = "move it away or pass a new study.name"
_RESUMABLE = "fix that and run the same command again to resume"


def db_sentence(exc: BaseException, where: str) -> str:
    """One sentence for a failure of the study's database (SQLite message mapped to a cause).

    Parameters
    ----------
    exc : BaseException
        The SQLAlchemy or Optuna storage error.
    where : str
        The storage named (:func:`storage_where`).

    Returns
    -------
    str
    """
    msg = _root_message(exc)
    low = msg.lower()
    for needle, clause in _DB_FAULTS:
        if needle in low:
            todo = _DAMAGED if "damaged" in clause or "incompatible" in clause else _RESUMABLE
            return f"{where} {clause}; {todo}."
    return f"{where} failed ({msg}); {_DAMAGED}."


def _root_message(exc: BaseException) -> str:
    """The first line of the innermost database message of an exception chain."""
    chain = list(_chain(exc))
    for e in reversed(chain):
        orig = getattr(e, "orig", None)
        if orig is not None:
            return _first_line(orig)
    return _first_line(chain[-1])


def _first_line(exc: BaseException) -> str:
    text = " ".join(str(exc).strip().splitlines()[:1]).strip() or type(exc).__name__
    return text.rstrip(".")


@contextmanager
def storage_faults(where: str) -> Iterator[None]:
    """Turn failures of the study storage or the file system into one :class:`StorageError`.

    Parameters
    ----------
    where : str
        The storage named in the sentence (:func:`storage_where`).
    """
    try:
        yield
    except WorkbenchError:
        raise
    except Exception as exc:
        fault = storage_fault(exc, where)
        if fault is None:
            raise
        raise fault from exc


def storage_fault(exc: BaseException, where: str) -> StorageError | None:
    """The :class:`StorageError` of a storage failure, or None for anything else (a bug).

    A failure caused by a full disk or a read-only folder anywhere in its chain is that fault
    (Optuna's journal lock, for one, reports a failed release instead of the full disk); the
    innermost such cause is named. So is a database error anywhere in the chain (Optuna fails
    an assertion when it cannot store a failed trial), mapped by :func:`db_sentence`.

    Parameters
    ----------
    exc : BaseException
        The failure caught around the study's storage or an export.
    where : str
        The storage named in the sentence (:func:`storage_where`); also the path named when
        the file-system fault carries none.

    Returns
    -------
    StorageError or None
        The fault in one sentence, or None when the failure is not a storage fault.
    """
    import sqlalchemy.exc

    cause = _storage_cause(exc)
    if cause is not None:
        path = str(cause.filename or where)
        if ".journal.lock" in path:  # Optuna's lock files of the journal: name the journal
            path = path.split(".lock", 1)[0]
        return StorageError(storage_sentence(cause, "write", path))
    db_errors = (optuna.exceptions.StorageInternalError, sqlalchemy.exc.SQLAlchemyError)
    for e in _chain(exc):  # Optuna may raise its own error while handling the database's
        if isinstance(e, db_errors) or "no longer compatible" in str(e):
            return StorageError(db_sentence(e, where))
    return None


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
        The trial's position among the trials that count (:func:`trial_ordinal`).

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
    abandoned ones left out (:func:`is_abandoned`). The wrapped sampler is seeded with
    :func:`trial_seed` of it, so a study resumed after a kill proposes, position for position,
    what the uninterrupted study proposed. CMA-ES also mixes the trial number into its seed: it
    sees the trial numbered by its position. TPE sees the real number (it tells the trial apart
    from the other running ones by it, its "constant liar"). Before anything is sampled the trial
    records its owner process (:func:`owner_alive` uses it on resume), the worker, its position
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
        This process (:func:`this_owner`).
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


def _n_finished(study) -> int:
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
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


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


def default_params(params: list[Param], base: DictConfig) -> dict | None:
    """The configured (paper's) settings as Optuna parameters, or None outside the space.

    Parameters
    ----------
    params : list of Param
        The search space.
    base : DictConfig
        The experiment config (the conditions of conditional parameters).

    Returns
    -------
    dict or None
        Parameter name to default value; None when a default lies outside its range or choices
        (the defaults are then evaluated beside the study, not as a trial).
    """
    out = {}
    for p in params:
        if p.when and any(str(_get(base, k)) != str(v) for k, v in p.when.items()):
            continue
        v = p.default
        if p.type == "categorical":
            ok = any(type(v) is type(c) and v == c for c in p.choices)
        else:
            ok = (
                isinstance(v, int | float)
                and not isinstance(v, bool)
                and p.low <= v <= p.high
                and (p.type == "float" or float(v).is_integer())
            )
        if not ok:
            log.warning(
                f"the default {p.key}={v!r} lies outside the search space of {p.name!r}: the "
                "defaults are evaluated beside the study, not as its trial 0"
            )
            return None
        out[p.name] = v
    return out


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
        Whether this process created the study (:func:`open_study`).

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
        return {
            "space": self.space,
            "objective": str(self.st.objective),
            "train": self.train,
            "test": self.test,
            "history_s": float(self.base.case.history_s),
        }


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


def open_study(plan: Plan, storage, owner: dict):
    """Create the study, or load it if it exists (safe when processes start it together).

    Parameters
    ----------
    plan : Plan
        The checked config.
    storage : optuna.storages.BaseStorage
        Its storage.
    owner : dict
        This process (:func:`this_owner`).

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
    if old is not None and old != spec:
        raise ConfigError(
            f"study {plan.name!r} exists with a different search space, objective or split; "
            "use another study.name (or delete its folder)."
        )
    if old is None:
        study.set_user_attr("spec", spec)
    return study, created


class _TrialFailed(Exception):
    """The objective's verdict on a trial: the setting failed (recorded as ``error``)."""


def make_objective(plan: Plan):
    """The Optuna objective of a plan: sample, score on the training samples, record.

    A setting the workbench refuses fails its trial (``error`` attribute, the study goes on); a
    storage fault stops the study (the trial is abandoned and run again on resume).
    """

    def objective(trial):
        try:
            return _score(trial, plan)
        except (optuna.TrialPruned, _TrialFailed):
            raise
        except BaseException as exc:  # Ctrl-C, a storage fault: stopped from outside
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
        if _n_finished(study) >= n_total:
            study.stop()

    return callback


def optimize(study, plan: Plan) -> None:
    """Run trials in this worker until the study has ``plan.n_total`` trials that count.

    The given parameters of abandoned trials (the defaults) are enqueued again first
    (:func:`requeue_fixed`); a trial the objective fails does not stop the study.

    Parameters
    ----------
    study : optuna.Study
        The study (:func:`open_study`).
    plan : Plan
        The checked config (trials to reach, objective, ``study.timeout_s``).
    """
    if _n_finished(study) >= plan.n_total:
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
            f"study {plan.name!r} ({storage_kind(plan.st)} storage): {_n_finished(study)} of "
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
    return f"stopped by {type(exc).__name__}: {_first_line(exc)}"


def _selection(sel):
    return OmegaConf.to_container(sel) if not isinstance(sel, str | int) else sel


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
        log.warning("no completed trial yet: nothing to evaluate on the held-out samples")
        return out
    best, dtrial = best_trial(study, names), defaults_trial(study)
    tuned = _values_of(best, params, base)
    defaults = {
        p.key: p.default
        for p in params
        if not p.when or all(str(_get(base, k)) == str(v) for k, v in p.when.items())
    }
    cached = study.user_attrs.get("heldout")
    key = {"best": best.number, "defaults": dtrial.number if dtrial else None, "test": test}
    if cached and cached.get("key") == key:
        table = cached["table"]
    else:
        log.info(
            f"held-out evaluation of trial {best.number} and of the defaults on {len(test)} samples"
        )
        table = _heldout_table(best, dtrial, tuned, defaults, base, train, test, chunk)
        study.set_user_attr("heldout", {"key": key, "table": table})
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


def _heldout_table(best, dtrial, tuned, defaults, base, train, test, chunk) -> dict:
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


def export(study, params, summary, folder: Path, conf_out: Path, base, names, plots: bool):
    """Write trials.nc, the figures and, if the defaults are beaten, the tuned settings.

    The tuned configs and ``best_overrides.txt`` are written only when the best trial beats the
    defaults on the training objective; otherwise the ones a previous run of this study name
    wrote are removed (they would present settings this study does not support).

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
    paths = {"trials": folder / "trials.nc"}
    write_netcdf_atomic(trials_dataset(study, params, summary, base, names), paths["trials"])
    if summary.get("defaults_beaten"):
        paths.update(write_tuned(study.study_name, summary, folder, conf_out, base))
    else:
        summary["removed"] = [
            str(p) for p in remove_stale_tuned(study.study_name, folder, conf_out)
        ]
    if plots:
        paths.update(save_plots(study, folder / "plots", names))
    return paths


def trials_dataset(study, params, summary, base, names):
    """The study as an :class:`xarray.Dataset` (trial x parameters, metrics, held-out table).

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space (one ``param_<name>`` variable each).
    summary : dict
        :func:`held_out` result (training and test samples, the held-out table).
    base : DictConfig
        The experiment config the trials started from (stored as ``config_yaml``).
    names : tuple of str
        Objective names (one ``objective_<name>`` variable each).

    Returns
    -------
    xarray.Dataset
        Dimension ``trial`` (and ``train_sample``, ``samples_done``; ``setting``, ``split``
        and ``test_sample`` with a held-out table), CF attributes on every variable.
    """
    import xarray as xr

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
            {"long_name": "sampler seed of the trial (study seed, worker, ordinal)"},
        ),
        "overrides": (
            "trial",
            np.array([t.user_attrs.get("overrides", "") for t in trials]),
            {"long_name": "the trial's settings as Hydra overrides"},
        ),
        "error": (
            "trial",
            np.array([t.user_attrs.get("error", "") for t in trials]),
            {"long_name": "why the objective failed the trial"},
        ),
        "abandoned": (
            "trial",
            np.array([_abandoned_reason(t) for t in trials]),
            {"long_name": "why the trial was abandoned (it does not count; its position re-ran)"},
        ),
        "ordinal": (
            "trial",
            np.array([t.user_attrs.get("ordinal", -1) for t in trials]),
            {"long_name": "position among the trials that count (seeds the sampler)"},
        ),
        "defaults": (
            "trial",
            np.array([bool(t.user_attrs.get("defaults")) for t in trials]),
            {"long_name": "the trial of the default (paper) settings"},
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
    return ds


def _abandoned_reason(trial) -> str:
    if not is_abandoned(trial):
        return ""
    return str(trial.user_attrs.get("abandoned", "stopped from outside the objective"))


def _tuned_header(name: str) -> str:
    return f"# Tuned by `python -m workbench.tune` (study {name}, trial "


def write_tuned(name: str, summary: dict, folder: Path, conf_out: Path, base) -> dict:
    """Write the tuned filter and model configs and ``best_overrides.txt`` (atomically).

    Parameters
    ----------
    name : str
        The study name (the configs are ``tuned_<name>.yaml``).
    summary : dict
        :func:`held_out` result with the defaults beaten (``best_settings``,
        ``best_overrides``, ``best_trial``, ``heldout``).
    folder : Path
        The study folder (``best_overrides.txt``).
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<name>.yaml``).
    base : DictConfig
        The experiment config the trials started from.

    Returns
    -------
    dict
        ``tuned_filter``, ``tuned_model`` and ``overrides`` to the path written.
    """
    from workbench.results import now_iso

    paths = {}
    tuned = with_values(base, summary["best_settings"])
    label = f"tuned_{name}"
    OmegaConf.update(tuned, "model.name", label, merge=False)
    # the study's history (long windows, threshold calibration) travels with the model
    hist = max(float(tuned.case.history_s), float(tuned.model.get("min_history_s", 0)))
    OmegaConf.update(tuned, "model.min_history_s", hist, merge=False)
    for group in ("filter", "model"):
        path = conf_out / group / f"{label}.yaml"
        text = (
            f"{_tuned_header(name)}{summary['best_trial']}, {now_iso()}); use filter={label} "
            f"model={label}.\n# Held-out RMSE: tuned {summary['heldout']['tuned']['test']:.4f}, "
            f"default {summary['heldout']['default']['test']:.4f}.\n"
            + OmegaConf.to_yaml(tuned[group])
        )
        write_text_atomic(path, text)
        paths[f"tuned_{group}"] = path
    paths["overrides"] = folder / "best_overrides.txt"
    write_text_atomic(paths["overrides"], summary["best_overrides"] + "\n")
    return paths


def remove_stale_tuned(name: str, folder: Path, conf_out: Path) -> list[Path]:
    """Remove the tuned configs and ``best_overrides.txt`` an earlier run of ``name`` wrote.

    Only files this module wrote are removed: a tuned config must start with its header.

    Parameters
    ----------
    name : str
        The study name.
    folder : Path
        The study folder (``best_overrides.txt``).
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<name>.yaml``).

    Returns
    -------
    list of Path
        The files removed.
    """
    out = []
    for path in [conf_out / g / f"tuned_{name}.yaml" for g in ("filter", "model")]:
        with guarded("read", path):
            ours = path.is_file() and path.read_text().startswith(_tuned_header(name))
        if ours:
            out.append(path)
    if (folder / "best_overrides.txt").is_file():
        out.append(folder / "best_overrides.txt")
    for path in out:
        with guarded("remove", path):
            path.unlink()
        log.warning(f"removed {path}: the defaults are not beaten, the file was stale")
    return out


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

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    out: dict[str, Path] = {}
    if len(complete) < 2:
        return out
    ensure_dir(folder)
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
            try:
                atomic_write(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110, format="png"))
            finally:
                plt.close(fig)
            out[f"plot_{name}"] = path
    return out


def _top_params(study, k: int, numeric_only: bool = True) -> list[str]:
    """The ``k`` most important (numeric) parameters (fANOVA; contour and parallel plots)."""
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
    gone = summary.get("n_abandoned", 0)
    tab = Table(
        title=f"study {summary['study']}: mean overall RMSE (8 displacement channels), "
        f"{summary['n_complete']} of {summary['n_trials'] - gone} trials complete"
        + (f" ({gone} abandoned and run again)" if gone else "")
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
        if s == "tuned" and summary.get("best_trial") == summary.get("defaults_trial"):
            label += " (the defaults)"
        tab.add_row(label, f"{h['train']:.4f}", f"{h['test']:.4f}")
    con.print(tab)
    if summary.get("defaults_beaten"):
        con.print(f"best settings: {summary['best_overrides']}")
    else:
        con.print(f"[bold]{summary['verdict']}[/bold]")
    for k, v in summary.get("paths", {}).items():
        con.print(f"  {k}: {v}")


@hydra.main(config_path=conf_dir(), config_name="tune", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        summary = run_study(cfg)
    except WorkbenchError as exc:
        if multirun:
            log.error(f"worker {cfg.get('worker')} failed: {exc}")
            _FAILED.append("user")
            return
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        if multirun:
            raise
        print(
            f"interrupted: study {cfg.study.name!r} stopped; its running trial is marked "
            "failed and runs again when the same command resumes the study.",
            file=sys.stderr,
        )
        sys.exit(INTERRUPTED)
    print_summary(summary)


_FAILED: list[str] = []


def main() -> int:
    """Entry point of ``python -m workbench.tune`` (exit 2 with one sentence on bad input)."""
    return run_hydra_app(_hydra_main, lambda: list(_FAILED))


if __name__ == "__main__":
    # run the imported module, not this __main__ copy: one set of module globals (the Hydra
    # task, the failure list, what launcher workers unpickle)
    from workbench.tune import main as _main

    sys.exit(_main())
