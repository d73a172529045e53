"""Fault injection for the command-line tests (tests/faults.py puts this folder on PYTHONPATH).

Python imports ``sitecustomize`` at start-up; this one reads ``WORKBENCH_TEST_FAULT`` and, if
set, patches the process so that the named fault happens for real inside the unchanged
workbench code. Several faults are separated by ``;``. Each is ``kind:argument``:

``enospc:N``
    The disk fills after N successful file writes: opening a file for writing, creating a
    temporary file, a folder, a link, and netCDF writes then fail with ENOSPC (a netCDF write
    leaves a partial file behind first and fails with "NetCDF: HDF error", as the library does).
``enospc_on:GLOB``
    The disk fills at the first write to a path matching GLOB (fnmatch on the whole path, e.g.
    ``*/result.nc*`` also matches its temporary file); every write after it fails too.
``readonly:PREFIX``
    Everything under PREFIX is read-only (EACCES), also for root (who ignores chmod).
``kill:NAME:N``
    SIGKILL the process on the N-th (1-based) call of NAME, one of ``replace`` (before
    ``os.replace``), ``replaced`` (right after it), ``rmtree``, ``to_netcdf``, or a dotted
    ``module.function`` (before it runs).
``interrupt:NAME:N``
    Raise KeyboardInterrupt (Ctrl-C) at the same places.
``sqlite:full:N`` / ``sqlite:readonly:N``
    After N SQL statements that write (INSERT, UPDATE, DELETE, CREATE, ...), every write
    through SQLAlchemy fails as SQLite reports a full disk ("database or disk is full") or a
    read-only file ("attempt to write a readonly database"); SQLite's own C-level file writes
    cannot be intercepted otherwise.
``barrier:NAME:DIR:K``
    On the first call of NAME, wait until K processes have reached it (each leaves a file in
    DIR; at most 60 s): processes started together then race at exactly that point.

A dotted NAME of a module run with ``python -m`` is patched when the module is imported under
its own name (the entry point then runs the imported module, not its ``__main__`` copy).
"""

from __future__ import annotations

import errno
import os

_SPEC = os.environ.get("WORKBENCH_TEST_FAULT", "")


def _install() -> None:  # noqa: C901 - one switch over the fault kinds
    import builtins
    import fnmatch
    import importlib
    import io
    import shutil
    import signal
    import sys

    faults = [f.split(":") for f in _SPEC.split(";") if f]
    counts: dict[str, int] = {}
    state = {"writes": 0}
    full_on_hit = [False]
    full_after = next((int(f[1]) for f in faults if f[0] == "enospc"), None)
    full_on = next((f[1] for f in faults if f[0] == "enospc_on"), None)
    readonly = [os.path.abspath(f[1]) for f in faults if f[0] == "readonly"]
    hooks = [(f[0], f[1], int(f[2])) for f in faults if f[0] in ("kill", "interrupt")]
    barriers = [(f[1], f[2], int(f[3])) for f in faults if f[0] == "barrier"]

    def hit(name: str) -> None:
        for what, folder, k in barriers:
            if what == name and not counts.get(f"barrier:{name}"):
                counts[f"barrier:{name}"] = 1
                _wait_at_barrier(folder, k)
        for kind, what, n in hooks:
            if what != name:
                continue
            counts[name] = counts.get(name, 0) + 1
            if counts[name] == n:
                if kind == "kill":
                    sys.stdout.flush()
                    sys.stderr.flush()
                    os.kill(os.getpid(), signal.SIGKILL)
                raise KeyboardInterrupt

    def check_write(path, frees: bool = False) -> None:
        try:
            p = os.path.abspath(os.fspath(path))
        except TypeError:
            return
        for pre in readonly:
            if p == pre or p.startswith(pre.rstrip("/") + "/"):
                raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), p)
        if frees:  # no new data blocks: the readonly check only
            return
        if full_on is not None and fnmatch.fnmatch(p, full_on):
            full_on_hit[0] = True
        state["writes"] += 1
        if (full_after is not None and state["writes"] > full_after) or full_on_hit[0]:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), p)

    real_open, real_os_open = io.open, os.open

    def fake_open(file, mode="r", *a, **k):
        if isinstance(file, str | bytes | os.PathLike) and any(c in mode for c in "wax+"):
            check_write(file)
        return real_open(file, mode, *a, **k)

    def fake_os_open(path, flags, *a, **k):
        if flags & (os.O_WRONLY | os.O_RDWR | os.O_CREAT):
            check_write(path)
        return real_os_open(path, flags, *a, **k)

    builtins.open = io.open = fake_open
    os.open = fake_os_open

    def guard(name: str, func, n_paths: int = 1, label: str | None = None):
        # removing a file, and renaming or linking one, work on a full disk (no new blocks)
        frees = name in ("unlink", "remove", "rmdir", "replace", "rename", "link")

        def wrapper(*a, **k):
            hit(label or name)
            if name == "mkdir" and a and os.path.isdir(a[0]):
                return func(*a, **k)  # an existing folder: FileExistsError, as without a fault
            for p in a[:n_paths]:
                check_write(p, frees)
            out = func(*a, **k)
            if name == "replace":
                hit("replaced")
            return out

        return wrapper

    os.mkdir = guard("mkdir", os.mkdir)
    os.replace = guard("replace", os.replace, 2)
    os.rename = guard("rename", os.rename, 2)
    os.link = guard("link", os.link, 2)
    os.unlink = guard("unlink", os.unlink)
    os.remove = guard("remove", os.remove)
    os.rmdir = guard("rmdir", os.rmdir)
    real_rmtree = shutil.rmtree

    def fake_rmtree(path, *a, **k):
        hit("rmtree")
        check_write(path, frees=True)
        return real_rmtree(path, *a, **k)

    shutil.rmtree = fake_rmtree

    def patch_xarray() -> None:
        import xarray as xr

        real_to_netcdf = xr.Dataset.to_netcdf

        def to_netcdf(self, path=None, *a, **k):
            hit("to_netcdf")
            if path is not None:
                try:
                    check_write(path)
                except OSError as exc:
                    if exc.errno == errno.ENOSPC:  # the library writes part, then fails
                        with real_open(path, "wb") as fh:
                            fh.write(b"\x89HDF\r\n\x1a\n" + b"\0" * 64)
                        raise RuntimeError("NetCDF: HDF error") from None
                    raise
            return real_to_netcdf(self, path, *a, **k)

        xr.Dataset.to_netcdf = to_netcdf

    sqlite = next(((f[1], int(f[2])) for f in faults if f[0] == "sqlite"), None)
    if sqlite is not None:
        _defer_call("sqlalchemy.engine.default", lambda: _patch_sqlite(*sqlite))
    for _kind, what, _ in hooks + [("barrier", b[0], 0) for b in barriers]:
        if "." in what and what not in ("replace", "replaced"):
            mod_name, func_name = what.rsplit(".", 1)
            _defer(mod_name, func_name, hit, what, importlib)
    _defer_call("xarray", patch_xarray)


def _defer_call(module: str, func) -> None:
    """Run ``func`` once ``module`` has been imported (import hook)."""
    import sys

    if module in sys.modules:
        func()
        return

    class Finder:
        busy = False

        def find_spec(self, name, path=None, target=None):  # noqa: ARG002
            if name != module or self.busy:
                return None
            import importlib.util

            self.busy = True  # stays installed until the module runs: ``-m`` only looks it up
            try:
                spec = importlib.util.find_spec(name)
            finally:
                self.busy = False
            loader = spec.loader
            real_exec = loader.exec_module

            def exec_module(mod):
                if self in sys.meta_path:
                    sys.meta_path.remove(self)
                real_exec(mod)
                func()

            loader.exec_module = exec_module
            return spec

    sys.meta_path.insert(0, Finder())


_SQLITE_FAULTS = {
    "full": "database or disk is full",
    "readonly": "attempt to write a readonly database",
}
_SQL_WRITES = ("INSERT", "UPDATE", "DELETE", "CREATE", "DROP", "ALTER", "REPLACE")


def _patch_sqlite(kind: str, after: int) -> None:
    """Make SQL writes fail as SQLite does once ``after`` of them have succeeded."""
    import sqlite3

    from sqlalchemy.engine.default import DefaultDialect

    done = [0]

    def guard(real):
        def wrapper(self, cursor, statement, *a, **k):
            if str(statement).lstrip().upper().startswith(_SQL_WRITES):
                done[0] += 1
                if done[0] > after:
                    raise sqlite3.OperationalError(_SQLITE_FAULTS[kind])
            return real(self, cursor, statement, *a, **k)

        return wrapper

    for name in ("do_execute", "do_executemany", "do_execute_no_params"):
        setattr(DefaultDialect, name, guard(getattr(DefaultDialect, name)))


def _wait_at_barrier(folder: str, k: int, timeout: float = 60.0) -> None:
    """Leave this process's mark in ``folder`` and wait until ``k`` marks are there."""
    import time

    os.makedirs(folder, exist_ok=True)
    with open(os.path.join(folder, str(os.getpid())), "w"):
        pass
    t0 = time.monotonic()
    while len(os.listdir(folder)) < k and time.monotonic() - t0 < timeout:
        time.sleep(0.01)


def _defer(mod_name: str, func_name: str, hit, label: str, importlib) -> None:
    def patch() -> None:
        mod = importlib.import_module(mod_name)
        real = getattr(mod, func_name)

        def wrapper(*a, **k):
            hit(label)
            return real(*a, **k)

        setattr(mod, func_name, wrapper)

    _defer_call(mod_name, patch)


if _SPEC:
    _install()
