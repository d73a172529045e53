"""Where a study lives and how its storage is opened; storage faults in one sentence.

Storage: an SQLite file (``experiments/studies/<name>/study.db``) by default.
``study.storage=journal`` uses an Optuna journal file, safe for several worker processes on one
study::

    python -m workbench.tune -m worker=range(2) study.storage=journal hydra/launcher=joblib

Faults: a damaged or unreadable ``study.db`` or journal, a full disk or a read-only folder
(also as SQLite reports them) become one :class:`~workbench.errors.StorageError` sentence
naming the file and what to do (:func:`storage_faults`). Two processes creating the same new
SQLite study at once both succeed (the schema creation race is retried, :func:`open_rdb`;
SQLite waits 30 s for a lock). ``study.db`` relies on SQLite's transactions, the journal on
appends of whole lines (a partial last line of a dead writer is dropped under the journal's
lock, :func:`trim_partial_tail`). After a failed append Optuna's journal lock file may stay
behind; Optuna removes it after its grace period (30 s) on the next run.
"""

from __future__ import annotations

import logging
import os
import random
import time
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import optuna
from omegaconf import DictConfig

from workbench.errors import ConfigError, StorageError, WorkbenchError
from workbench.fsio import ensure_dir, guarded, is_storage_fault, safe_name, storage_sentence

log = logging.getLogger("workbench")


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
    a lock held by another process instead of failing at once, and every SQLite transaction
    takes the write lock when it begins (:func:`_immediate_transactions`).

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
            storage = optuna.storages.RDBStorage(url, engine_kwargs=kwargs)
            if url.startswith("sqlite"):
                _immediate_transactions(storage.engine)
            return storage
        except Exception as exc:
            if i == attempts - 1 or not _creation_race(exc):
                raise
            log.info("another process is creating the study storage: trying again")
            time.sleep(0.05 * 2**i * (1 + random.random()))
    raise AssertionError("unreachable")  # pragma: no cover


def _immediate_transactions(engine) -> None:
    """Make each SQLite transaction ``BEGIN IMMEDIATE`` (SQLAlchemy's pysqlite recipe).

    Optuna takes an enqueued (waiting) trial by reading that it waits and then marking it
    running, in one transaction. SQLite's default deferred transactions let two processes both
    read "waiting" before either writes, so both ran the same trial and the second could not
    record it ("Cannot tell a COMPLETE trial"; optuna issues 4002, 4621). With the write lock
    taken at BEGIN, the second process sees the trial running and takes another.
    """
    from sqlalchemy import event

    @event.listens_for(engine, "connect")
    def _no_implicit_begin(dbapi_connection, _record) -> None:
        dbapi_connection.isolation_level = None  # SQLAlchemy's BEGIN below is the only one

    @event.listens_for(engine, "begin")
    def _begin_immediate(conn) -> None:
        conn.exec_driver_sql("BEGIN IMMEDIATE")

    engine.dispose()  # connections made before the listeners: closed, reopened with them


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
                f"the study journal {str(path)!r} is damaged ({first_line(exc)}); move it "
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
            return first_line(orig)
    return first_line(chain[-1])


def first_line(exc: BaseException) -> str:
    """The first line of an exception's message, without its full stop (for sentences).

    Parameters
    ----------
    exc : BaseException
        The exception.

    Returns
    -------
    str
    """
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
