"""On-disk cache of generated records, keyed by a hash of everything that defines them.

Location: ``$WORKBENCH_CACHE_DIR`` if set, else ``$XDG_CACHE_HOME/fowt-workbench`` (default
``~/.cache/fowt-workbench``). Each entry is one netCDF file written atomically (temporary file
in the same folder, then ``os.replace``), so an interrupted run never leaves a half file behind;
an unreadable entry is rebuilt.
"""

from __future__ import annotations

import hashlib
import json
import os
import tempfile
from collections.abc import Callable
from pathlib import Path

import xarray as xr


def cache_dir() -> Path:
    """The cache folder (created on demand)."""
    env = os.environ.get("WORKBENCH_CACHE_DIR")
    if env:
        path = Path(env).expanduser()
    else:
        base = os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
        path = Path(base) / "fowt-workbench"
    path.mkdir(parents=True, exist_ok=True)
    return path


def key_hash(key: object) -> str:
    """SHA-256 (first 16 hex digits) of the canonical JSON form of a key."""
    text = json.dumps(key, sort_keys=True, default=str, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _umask_mode() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return 0o666 & ~mask


#: Permissions of written files: what a plain ``open`` would give (mkstemp makes them 0600).
_FILE_MODE = _umask_mode()


def write_netcdf_atomic(ds: xr.Dataset, path: Path, encoding: dict | None = None) -> None:
    """Write a dataset to ``path`` through a temporary file and an atomic rename.

    Parameters
    ----------
    ds : xarray.Dataset
        Dataset to write (netCDF4).
    path : Path
        Destination; its folder is created if needed.
    encoding : dict, optional
        Per-variable encoding (compression) passed to ``to_netcdf``.
    """
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    os.close(fd)
    try:
        ds.to_netcdf(tmp, encoding=encoding)
        os.chmod(tmp, _FILE_MODE)
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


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
    path = cache_dir() / f"{kind}-{h}.nc"
    if path.exists():
        try:
            return xr.load_dataset(path), True
        except (OSError, ValueError, RuntimeError):
            path.unlink(missing_ok=True)  # unreadable entry: rebuild
    ds = build()
    ds.attrs["cache_key"] = h
    write_netcdf_atomic(ds, path)
    return ds, False
