"""Files, the one way the workbench writes them: atomic, with one sentence for every fault.

Every file the workbench writes (results, job records, the job store, study exports, reports,
the data cache) goes through :func:`atomic_write` and its wrappers: the content is written to a
temporary file in the destination's folder and moved into place with :func:`os.replace`, so at
every instant the destination holds either the whole old file or the whole new one — a kill, a
full disk or a read-only folder never leaves a half-written file under its final name, and the
temporary file is removed when the write fails.

File-system faults become a :class:`~workbench.errors.StorageError` carrying one sentence that
names the path and the cause (full disk, read-only folder, permission denied), which the
command-line entry points print before exiting with code 2 (:func:`storage_sentence`).

Also here: :func:`safe_name` (names that become path components), :data:`FILE_MODE`,
:func:`pid_exists` (whether the owner of a temporary folder or a trial still runs).

This module is the lowest layer: it imports nothing else of the workbench but its errors.
"""

from __future__ import annotations

import errno
import json
import os
import re
import tempfile
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

from workbench.errors import ConfigError, StorageError


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


_UMASK = _umask()
#: Permissions of written files: what a plain ``open`` would give (mkstemp makes them 0600).
FILE_MODE = 0o666 & ~_UMASK
#: Permissions of created folders: what a plain ``mkdir`` would give (mkdtemp makes them 0700).
DIR_MODE = 0o777 & ~_UMASK

_CAUSES = {
    errno.ENOSPC: "the disk is full (no space left on the device)",
    errno.EDQUOT: "the disk quota is exhausted",
    errno.EROFS: "the file system is read-only",
    errno.EACCES: "permission denied (the folder is read-only for this user)",
    errno.EPERM: "the operation is not permitted there",
    errno.ENAMETOOLONG: "the file name is too long",
    errno.ENOTDIR: "a part of the path is a file, not a folder",
    errno.EISDIR: "it is a folder, not a file",
}


def storage_sentence(exc: OSError, action: str = "write", path: object = None) -> str:
    """One sentence for a file-system fault: what could not be done where, and why.

    Parameters
    ----------
    exc : OSError
        The fault.
    action : str
        What was being done (``"write"``, ``"create the folder"``, ...).
    path : path-like, optional
        The file or folder concerned (default: the exception's ``filename``).

    Returns
    -------
    str
    """
    where = path if path is not None else (exc.filename or "a file")
    cause = _CAUSES.get(exc.errno or -1) or (exc.strerror or str(exc) or type(exc).__name__)
    return f"cannot {action} {str(where)!r}: {cause}."


def is_storage_fault(exc: BaseException) -> bool:
    """Whether an exception is a fault of the storage (full disk, read-only, permissions)."""
    return isinstance(exc, OSError) and exc.errno in _CAUSES


@contextmanager
def guarded(action: str, path: object) -> Iterator[None]:
    """Turn an :class:`OSError` raised inside the block into a :class:`StorageError`.

    Parameters
    ----------
    action : str
        What the block does (for the sentence).
    path : path-like
        The file or folder concerned.
    """
    try:
        yield
    except StorageError:
        raise
    except OSError as exc:
        raise StorageError(storage_sentence(exc, action, path)) from exc


def ensure_dir(path: Path) -> Path:
    """Create a folder (and its parents) or raise one clear :class:`StorageError`."""
    path = Path(path)
    with guarded("create the folder", path):
        path.mkdir(parents=True, exist_ok=True)
    return path


def _netcdf_fault(exc: BaseException, path: Path) -> StorageError | None:
    """A netCDF library failure while writing (``NetCDF: HDF error``) as a storage sentence."""
    if not isinstance(exc, RuntimeError) or "NetCDF" not in str(exc):
        return None
    try:
        st = os.statvfs(path.parent)
        full = st.f_bavail * st.f_frsize < 1 << 20
    except OSError:
        full = False
    cause = (
        "the disk is full (no space left on the device)"
        if full
        else f"the netCDF library failed ({exc})"
    )
    return StorageError(f"cannot write {str(path)!r}: {cause}.")


def atomic_write(path: Path, write: Callable[[Path], None], *, mode: int | None = None) -> Path:
    """Write a file through a temporary file in its folder and an atomic rename.

    Parameters
    ----------
    path : Path
        Destination; its folder is created if needed.
    write : callable
        Called with the temporary file's path; writes the content there.
    mode : int, optional
        Permission bits of the file (default :data:`FILE_MODE`).

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    StorageError
        The folder cannot be created or written (full disk, read-only, permissions); the
        destination is unchanged and no temporary file is left behind.
    """
    path = Path(path)
    ensure_dir(path.parent)
    with guarded("write", path):
        fd, tmp_name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        write(tmp)
        os.chmod(tmp, FILE_MODE if mode is None else mode)
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if isinstance(exc, OSError) and not isinstance(exc, StorageError):
            raise StorageError(storage_sentence(exc, "write", path)) from exc
        fault = _netcdf_fault(exc, path)
        if fault is not None:
            raise fault from exc
        raise
    return path


def write_text_atomic(path: Path, text: str) -> Path:
    """Write a text file atomically (:func:`atomic_write`).

    Parameters
    ----------
    path : Path
        Destination.
    text : str
        Content.

    Returns
    -------
    Path
    """
    return atomic_write(Path(path), lambda tmp: tmp.write_text(text))


def write_json_atomic(obj: object, path: Path) -> Path:
    """Write JSON atomically (values JSON cannot hold are written as strings).

    Parameters
    ----------
    obj : object
        JSON-serialisable content.
    path : Path
        Destination.

    Returns
    -------
    Path
    """
    text = json.dumps(obj, indent=1, default=str)
    return write_text_atomic(Path(path), text)


def write_netcdf_atomic(ds, path: Path, encoding: dict | None = None) -> Path:
    """Write an :class:`xarray.Dataset` as netCDF4 atomically (:func:`atomic_write`).

    Parameters
    ----------
    ds : xarray.Dataset
        The dataset.
    path : Path
        Destination.
    encoding : dict, optional
        Per-variable encoding (compression) passed to ``to_netcdf``.
    """
    return atomic_write(Path(path), lambda tmp: ds.to_netcdf(tmp, encoding=encoding))


def link_atomic(src: Path, dst: Path) -> Path:
    """Make ``dst`` the same file as ``src`` (a hard link, else a copy), atomically.

    Parameters
    ----------
    src : Path
        An existing file that is never rewritten in place.
    dst : Path
        Destination.

    Returns
    -------
    Path
    """
    import shutil

    def write(tmp: Path) -> None:
        tmp.unlink()
        try:
            os.link(src, tmp)  # same file, no second copy (the source is never rewritten)
        except OSError as exc:
            if is_storage_fault(exc) and exc.errno != errno.EPERM:
                raise
            shutil.copyfile(src, tmp)

    return atomic_write(Path(dst), write, mode=os.stat(src).st_mode & 0o777)


_SAFE = re.compile(r"^[A-Za-z0-9][A-Za-z0-9._=,+@%-]*$")


def safe_name(value: object, what: str, *, max_len: int = 120) -> str:
    """A name that becomes one path component, checked: no separators, no ``..``, printable.

    Parameters
    ----------
    value : object
        The name (a study name, a sweep name, ...).
    what : str
        The setting it comes from (for the sentence).
    max_len : int
        Longest accepted name.

    Returns
    -------
    str

    Raises
    ------
    ConfigError
        If the name is empty, too long, or holds anything but letters, digits and
        ``. _ = , + @ % -`` (it must start with a letter or digit).
    """
    name = str(value)
    if not name or len(name) > max_len or not _SAFE.match(name) or ".." in name:
        raise ConfigError(
            f"{what} must be a plain name of up to {max_len} letters, digits and . _ - "
            f"(no path separators or '..'), got {name!r}."
        )
    return name


def path_component(text: object, max_len: int = 200) -> str:
    """Make any text safe as one path component: separators, ``..`` and NUL become ``_``.

    Everything else is kept (a sweep's job folders are named after their overrides, e.g.
    ``0_model.rank=3,case.samples=[S1,S2]``); an empty result becomes ``_``.

    Parameters
    ----------
    text : object
        Any text (its ``str``).
    max_len : int
        Longest result.

    Returns
    -------
    str
    """
    out = re.sub(r"[/\\\x00]", "_", str(text))
    out = re.sub(r"\.\.+", "_", out)
    return out[:max_len] or "_"


def pid_exists(pid: int) -> bool:
    """Whether a process of this id exists on this host (owners of temporary folders, trials).

    Parameters
    ----------
    pid : int
        Process id.

    Returns
    -------
    bool
        True also for a process of another user (it exists; it cannot be signalled).
    """
    if pid <= 0:
        return False
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextmanager
def build_lock(path: Path) -> Iterator[bool]:
    """Hold an exclusive advisory lock ``path`` while building what it guards.

    Two processes that need the same cache entry (two workers of a sweep, two test workers)
    build it once: the second waits and then finds the entry. The lock file stays (it is
    empty); the lock dies with its process, so a killed builder never blocks the next. Where
    no lock can be taken (a read-only folder, a file system without ``flock``) the body runs
    unlocked and the context yields ``False``.
    """
    try:
        import fcntl

        fd = os.open(path, os.O_RDWR | os.O_CREAT, 0o666 & ~_umask())
    except (ImportError, OSError):
        yield False
        return
    try:
        try:
            fcntl.flock(fd, fcntl.LOCK_EX)
        except OSError:
            yield False
            return
        yield True
    finally:
        os.close(fd)
