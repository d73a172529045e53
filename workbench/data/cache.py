"""On-disk cache of generated records, keyed by a hash of everything that defines them.

Location: ``$WORKBENCH_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/fowt-workbench`` (default
``~/.cache/fowt-workbench``). Each entry is one netCDF file written atomically (temporary file
in the same folder, then ``os.replace``; :mod:`workbench.fsio`), so an interrupted run never
leaves a half file behind; an unreadable entry is rebuilt. :func:`file_digest` keys external
input files (OpenFAST runs) by their content.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import warnings
from collections.abc import Callable
from pathlib import Path

import xarray as xr

from workbench.errors import DataError, StorageError
from workbench.fsio import build_lock, ensure_dir, write_json_atomic, write_netcdf_atomic


class CacheNotWritten(UserWarning):
    """A record was built but could not be kept in the cache (full disk, read-only folder).

    The record itself is right, so a run goes on with this warning; ``python -m workbench.data
    generate``, whose purpose is filling the cache, turns it into an error.
    """


def cache_dir() -> Path:
    """The cache folder (created on demand)."""
    env = os.environ.get("WORKBENCH_CACHE_DIR")
    if env:
        path = Path(env).expanduser()
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "fowt-workbench"
    return ensure_dir(path)


def key_hash(key: object) -> str:
    """SHA-256 (first 16 hex digits) of the canonical JSON form of a key."""
    text = json.dumps(key, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def file_digest(path: Path) -> str:
    """SHA-256 (first 16 hex digits) of a file's content, remembered per file state.

    The digest is kept in ``digests.json`` of the cache folder under the file's device, inode,
    size and modification time in nanoseconds, so an unchanged file is hashed once; a file
    replaced by another (even of the same size, in the same second) gets a new digest.

    Parameters
    ----------
    path : Path
        The file.

    Returns
    -------
    str

    Raises
    ------
    DataError
        If the file cannot be read.
    """
    path = Path(path)
    try:
        st = path.stat()
    except OSError as exc:
        raise DataError(f"cannot read {str(path)!r}: {exc.strerror or exc}.") from None
    state = f"{path.resolve()}|{st.st_dev}:{st.st_ino}:{st.st_size}:{st.st_mtime_ns}"
    if state not in _DIGESTS:
        try:
            book_path: Path | None = cache_dir() / "digests.json"
        except StorageError:  # no cache folder: hash, but remember only in this process
            book_path = None
        book = _read_digests(book_path) if book_path else {}
        if state not in book:
            book[state] = _sha256(path)
            if book_path is not None:
                with contextlib.suppress(StorageError):  # only remembering it failed
                    write_json_atomic(book, book_path)
        _DIGESTS[state] = book[state]
    return _DIGESTS[state]


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    try:
        with path.open("rb") as fh:
            for block in iter(lambda: fh.read(1 << 20), b""):
                h.update(block)
    except OSError as exc:
        raise DataError(f"cannot read {str(path)!r}: {exc.strerror or exc}.") from None
    return h.hexdigest()[:16]


#: Digests computed in this process, by file state (path, device, inode, size, mtime_ns).
_DIGESTS: dict[str, str] = {}


def _read_digests(path: Path) -> dict[str, str]:
    try:
        book = json.loads(path.read_text())
    except (OSError, ValueError):
        return {}  # absent or damaged: digests are recomputed
    return book if isinstance(book, dict) else {}


def cached_dataset(
    kind: str, key: dict, build: Callable[[], xr.Dataset]
) -> tuple[xr.Dataset, bool]:
    """Return the cached dataset for ``key`` or build, store and return it.

    Parameters
    ----------
    kind : str
        File-name prefix (e.g. ``"record-DLC2"``).
    key : dict
        Everything that defines the dataset (JSON-serialisable).
    build : callable
        Produces the dataset on a miss.

    Returns
    -------
    (xarray.Dataset, bool)
        The dataset (loaded into memory) and whether it came from the cache.
    """
    h = key_hash(key)
    try:
        path = cache_dir() / f"{kind}-{h}.nc"
    except StorageError as exc:  # no cache folder: the record is built, only not kept
        warnings.warn(CacheNotWritten(f"the data cache is not usable: {exc}"), stacklevel=2)
        ds = build()
        ds.attrs["cache_key"] = h
        return ds, False
    found = _load(path)
    if found is not None:
        return found, True
    with build_lock(path.with_name(f".{path.name}.lock")):  # one builder per entry at a time
        found = _load(path)  # built by another process while this one waited
        if found is not None:
            return found, True
        ds = build()
        ds.attrs["cache_key"] = h
        try:
            write_netcdf_atomic(ds, path)
        except StorageError as exc:  # the record is right; only keeping it failed
            warnings.warn(CacheNotWritten(f"the data cache was not updated: {exc}"), stacklevel=2)
    return ds, False


def _load(path: Path) -> xr.Dataset | None:
    """The cached entry, or None when it is absent or unreadable (then it is removed)."""
    if not path.exists():
        return None
    try:
        return xr.load_dataset(path)
    except (OSError, ValueError, RuntimeError, KeyError):
        with contextlib.suppress(OSError):
            path.unlink()  # unreadable entry: rebuilt by the caller
    return None
