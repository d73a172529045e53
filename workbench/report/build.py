"""Assemble the report: inputs -> tables and figures -> ``index.md`` and ``index.html``.

The output folder ``NAME`` holds ``index.md`` (figures linked from ``figures/``), ``index.html``
(self-contained: figures inlined), ``figures/*.png`` and ``report.json``: the inputs, the
skipped items, the timings, and the manifest that marks the folder as a report,
``"workbench_report": 1`` with the list of ``files`` the report wrote. What the document says
(its sections, tables and figures in order) is :func:`workbench.report.contents.document`.

A build never deletes what a report did not write, never leaves half a report under ``NAME``,
and repairs what a killed build left behind. The decisions:

Which folder may be replaced
    ``NAME`` may be new, an empty folder, or a folder a report was written to: its
    ``report.json`` carries ``workbench_report`` and the folder holds nothing its ``files`` do
    not list. A report written before the manifest existed (the committed ``reports/paper/``) is
    accepted when its ``report.json`` has ``inputs`` and ``figures`` and the folder holds nothing
    but ``index.html``, ``index.md``, ``report.json`` and ``figures/<figure>.png`` of the figures
    listed. Anything else (a sweep folder, a job store, a report with a file added by hand, a
    file, a symbolic link) is refused with one sentence before anything is written. The check is
    repeated just before the swap. The old report's folders must be writable, else its copy
    could not be deleted after the swap: the build is refused before it starts.

How it is replaced
    The new report is written to a hidden sibling ``.NAME.new.<owner>.<random>`` (``<owner>``:
    a tag of the host name, ``-``, the process id). Once complete it is swapped with ``NAME`` in
    one atomic exchange (Linux ``renameat2(RENAME_EXCHANGE)``), so at every instant ``NAME``
    holds the whole old or the whole new report; the old one, now under the hidden name, is then
    deleted. Where the exchange is unsupported (other systems, some network file systems) the
    old report is renamed aside to ``.NAME.old.<owner>.<random>``, the new one renamed to
    ``NAME`` and the aside copy deleted: between the two renames (one folder, microseconds)
    ``NAME`` is absent and the whole old report sits in the aside folder. A Ctrl-C there puts it
    back at once; a kill there is repaired by the next build.

Repair by the next build
    Every build first looks beside ``NAME`` for hidden folders of these forms that hold report
    files only (whole or partly deleted) and whose build is over: on this host its process is
    gone; on another host (a shared folder) or after a reused process id, untouched for
    :data:`STALE_AFTER_S`. Folders of running builds are left alone, so concurrent builds never
    delete each other's work. If ``NAME`` is absent and one of them is a whole old report
    (``.NAME.old.*`` with ``index.html`` and a readable ``report.json``: a build was killed
    between the two renames), it is renamed back to ``NAME``: the last build that finished is
    restored, not the one that was killed (its report was complete on disk but never announced).
    Then the others are deleted. Folders ``.NAME.xxxxxxxx`` of builds older than the manifest
    carry no process id: they are deleted once older than :data:`STALE_AFTER_S`, unless they
    hold a whole report (which could be the only copy, or someone's): those are left alone.

Faults
    File-system faults (full disk, read-only folder, permissions, matplotlib's ``savefig``
    among them) become one :class:`~workbench.errors.StorageError` sentence naming ``NAME``; a
    damaged input becomes one :class:`~workbench.errors.DataError` sentence naming the file
    (:func:`~workbench.report.inputs.reading`). Ctrl-C raises :class:`Interrupted`, whose text
    says which report is in place. In every case the hidden folder is removed and, unless the
    swap was done, the old report is untouched. A build that loses a race with a concurrent
    build of the same ``NAME`` fails with a storage sentence and loses nothing. Files are not
    synced to the disk: a killed process loses nothing, a power cut may.
"""

from __future__ import annotations

import ctypes
import errno
import functools
import hashlib
import json
import os
import re
import secrets
import shutil
import socket
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path, PurePosixPath

from workbench import __version__
from workbench.errors import DataError, StorageError
from workbench.fsio import DIR_MODE, ensure_dir, guarded, pid_exists, storage_sentence
from workbench.report.contents import document
from workbench.report.document import Figure
from workbench.report.figures import PAPER_FIGURES
from workbench.report.inputs import Inputs, load_inputs, reading
from workbench.results import now_iso

#: Key of ``report.json`` that marks a folder as a report; its value is the format version.
MARKER = "workbench_report"
#: The manifest of a report folder.
MANIFEST = "report.json"
#: What a report folder holds at its top level (``figures`` holds ``*.png`` only).
REPORT_ENTRIES = frozenset({"index.md", "index.html", MANIFEST, "figures"})
#: Seconds after which a hidden folder beside the output is stale whoever made it (no build
#: takes hours; a process id may have been reused since).
STALE_AFTER_S = 6 * 3600.0

_AT_FDCWD = -100
_RENAME_EXCHANGE = 2


class Interrupted(KeyboardInterrupt):
    """Ctrl-C during a build; its text says in one sentence which report is in place."""


def build_report(
    args: list[str | Path],
    out: str | Path,
    *,
    title: str | None = None,
    progress: Callable[[str], None] | None = None,
) -> Path:
    """Build the report from stored results.

    Parameters
    ----------
    args : list of str or Path
        Sweep directories, ``results.nc``/``analysis.nc``/``trials.nc`` files
        (:mod:`workbench.report.inputs`).
    out : str or Path
        Output folder: new, empty, or an earlier report (replaced); anything else is refused
        (module docstring).
    title : str, optional
        Title (default from the inputs).
    progress : callable, optional
        Called with a line per stage.

    Returns
    -------
    Path
        ``out/index.html`` (absolute).

    Raises
    ------
    DataError
        Missing, damaged or unusable inputs, or an ``out`` that is not a report's folder (one
        sentence naming what to run or why).
    StorageError
        The report cannot be written (full disk, read-only folder, permissions).
    Interrupted
        Ctrl-C; the sentence says which report is in place.
    """
    say = progress or (lambda _m: None)
    t0 = time.perf_counter()
    out = _output_path(out)
    with guarded("write the report", out):
        _repair(out, say)
    inp = load_inputs(list(args))
    say(
        f"inputs read in {time.perf_counter() - t0:.1f} s: "
        + ", ".join(map(str, inp.paths.values()))
    )
    with guarded("replace the report", out):
        had_old = _check_output(out)
    try:
        with guarded("write the report", out), reading(inp):
            _build(inp, out, title, say, t0)
    except Interrupted:
        raise
    except KeyboardInterrupt:
        where = repr(str(out))
        kept = f"the old one at {where} is unchanged" if had_old else f"nothing is at {where}"
        raise Interrupted(f"interrupted; no report was written ({kept}).") from None
    say(f"report built in {time.perf_counter() - t0:.1f} s: {out / 'index.html'}")
    return out / "index.html"


# --------------------------------------------------------------------------- writing and swapping


def _build(inp: Inputs, out: Path, title, say, t0: float) -> None:
    """Write the report to a hidden sibling of ``out``, then swap it in."""
    ensure_dir(out.parent)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out.name}.new.{_owner()}.", dir=out.parent))
    try:
        tmp.chmod(DIR_MODE)  # mkdtemp makes it private; the report is for sharing
        _write(inp, tmp, title, say, t0)
        _check_output(out)  # again: nothing foreign may have appeared meanwhile
        old = _swap(tmp, out)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    _delete_old(old, out, say)


def _write(inp: Inputs, tmp: Path, title, say, t0: float) -> None:
    """Write every file of the report into ``tmp``; the manifest last."""
    (tmp / "figures").mkdir()
    doc, skipped = document(inp, tmp, title, say)
    (tmp / "index.md").write_text(doc.markdown(tmp))
    (tmp / "index.html").write_text(doc.html())
    files = {p.relative_to(tmp).as_posix() for p in tmp.rglob("*") if p.is_file()}
    meta = {
        MARKER: 1,
        "inputs": {k: str(v) for k, v in inp.paths.items()},
        "tables": [t.name for t in doc.tables],
        "figures": [f.name for f in doc.figures],
        "skipped": skipped,
        "built_at": now_iso(),
        "build_s": round(time.perf_counter() - t0, 2),
        "workbench_version": __version__,
        "files": sorted(files | {MANIFEST}),
    }
    (tmp / MANIFEST).write_text(json.dumps(meta, indent=2) + "\n")


def _swap(new: Path, out: Path) -> Path | None:
    """Put ``new`` at ``out``; return where the old report now is (None: there was none)."""
    if not os.path.lexists(out):
        os.rename(new, out)
        return None
    if _exchange(new, out):
        return new
    aside = out.with_name(f".{out.name}.old.{_owner()}.{secrets.token_hex(4)}")
    os.rename(out, aside)
    try:
        os.rename(new, out)
    except BaseException:
        os.rename(aside, out)  # a fault or Ctrl-C between the renames: the old one goes back
        raise
    return aside


def _exchange(a: Path, b: Path) -> bool:
    """Swap two paths in one atomic step (Linux); False where the system cannot."""
    fn = getattr(_libc(), "renameat2", None)
    if fn is None:
        return False
    if fn(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, errno.ENOTSUP):
        return False
    raise OSError(err, os.strerror(err), str(b))


@functools.cache
def _libc():
    """The C library with ``renameat2`` (glibc 2.28+), or None."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError):
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int
    return libc


def _delete_old(old: Path | None, out: Path, say) -> None:
    """Delete the replaced report; a failure costs only disk space (the next build retries)."""
    if old is None:
        return
    try:
        shutil.rmtree(old)
    except OSError as exc:
        why = storage_sentence(exc, "delete the old report", old)[:-1]
        say(f"warning: {why}; the next build retries.")
    except KeyboardInterrupt:
        raise Interrupted(
            f"interrupted after the new report was put in place at {str(out)!r}; the next "
            f"build deletes the old one left at {str(old)!r}."
        ) from None


# --------------------------------------------------------------------------- what may be replaced


def _output_path(out: str | Path) -> Path:
    """The output folder as an absolute path with a name."""
    path = Path(os.path.abspath(out))
    if not path.name:
        raise DataError(f"{str(out)!r} cannot hold a report: it is the root folder.")
    return path


def _check_output(out: Path) -> bool:
    """Whether ``out`` holds a report to replace; refuse what a report did not write.

    Raises
    ------
    DataError
        ``out`` is a file, a link, or a folder with anything a report did not write.
    StorageError
        A folder of the old report is read-only (its copy could not be deleted).
    """
    if out.is_symlink():
        raise _refused(out, "it is a symbolic link (name the folder it points to)")
    if not out.exists():
        return False
    if not out.is_dir():
        raise _refused(out, "it is a file, not a folder")
    why = _foreign(out)
    if why:
        raise _refused(out, why)
    for root, _dirs, _files in os.walk(out, onerror=_raise):
        if not os.access(root, os.W_OK | os.X_OK):
            denied = PermissionError(errno.EACCES, os.strerror(errno.EACCES), root)
            raise StorageError(storage_sentence(denied, "replace the report", out))
    return True


def _refused(out: Path, why: str) -> DataError:
    return DataError(
        f"refusing to replace {str(out)!r} with the report: {why}; choose a new or empty "
        "folder, or the folder of an earlier report."
    )


def _foreign(out: Path) -> str | None:
    """Why ``out`` is not only a report (None: it is empty or holds report files only)."""
    names = sorted(e.name for e in _entries(out))
    if not names:
        return None
    files = _written(_manifest(out))
    if files is None:
        return f"it is not a folder a report was written to (it holds {_some(names)})"
    dirs = {f"{q}/" for f in files for q in PurePosixPath(f).parents if str(q) != "."}
    dirs.add("figures/")  # even when no figure was drawn
    extra = [p for p in _tree(out) if p not in files and p not in dirs]
    return f"it holds files the report did not write ({_some(extra)})" if extra else None


def _written(meta: dict | None) -> set[str] | None:
    """The files a report's manifest says it wrote (None: not a report's manifest)."""
    if meta is None:
        return None
    listed = meta.get("files") if MARKER in meta else meta.get("figures")
    if not isinstance(listed, list) or not all(isinstance(f, str) for f in listed):
        return None
    if MARKER in meta:
        return {*listed, MANIFEST}
    if "inputs" not in meta:
        return None
    return {"index.html", "index.md", MANIFEST, *(f"figures/{f}.png" for f in listed)}


def _tree(folder: Path) -> list[str]:
    """Relative paths of everything below ``folder`` (folders end in ``/``; links not followed)."""
    found = []
    for root, dirs, files in os.walk(folder, onerror=_raise):
        rel = Path(root).relative_to(folder)
        found += [f"{(rel / d).as_posix()}/" for d in dirs]
        found += [(rel / f).as_posix() for f in files]
    return sorted(found)


def _some(names: list[str], n: int = 3) -> str:
    more = f" and {len(names) - n} more" if len(names) > n else ""
    return ", ".join(names[:n]) + more


# --------------------------------------------------------------------------- repair


def _repair(out: Path, say) -> None:
    """Restore or delete what killed builds left beside ``out`` (module docstring)."""
    stale = _stale(out)
    if not os.path.lexists(out):
        whole = [p for role, p in stale if role == "old" and _whole(p)]
        if whole:
            keep = max(whole, key=lambda p: p.stat().st_mtime)
            os.rename(keep, out)
            say(f"restored the report a killed build had moved aside to {keep.name}: {out}")
            stale = [(r, p) for r, p in stale if p != keep]
    for _role, path in stale:
        shutil.rmtree(path, ignore_errors=True)
    if stale:
        say(f"deleted {len(stale)} folder(s) that killed builds left beside {out}")


def _stale(out: Path) -> list[tuple[str, Path]]:
    """(role, folder) of the hidden folders beside ``out`` left by builds that are over."""
    if not out.parent.is_dir():
        return []
    pattern = re.compile(
        rf"\.{re.escape(out.name)}\.(?:(?P<role>new|old)\.(?P<host>[0-9a-f]{{6}})-"
        r"(?P<pid>\d+)\.[a-z0-9_]+|[a-z0-9_]{8})"
    )
    found = []
    for e in _entries(out.parent):
        m = pattern.fullmatch(e.name)
        if m is None or not e.is_dir(follow_symlinks=False):
            continue
        path = Path(e.path)
        try:
            if _report_files_only(path) and not _in_use(path, m):
                found.append((m["role"] or "legacy", path))
        except FileNotFoundError:  # another build removed it meanwhile
            continue
    return found


def _in_use(path: Path, m: re.Match) -> bool:
    """Whether the build that made ``path`` may still be running (or, legacy, must be kept)."""
    st = path.stat()
    if m["role"] is None:  # no owner recorded: only the age tells; a whole copy is kept
        return time.time() - st.st_mtime < STALE_AFTER_S or _whole(path)
    if time.time() - max(st.st_mtime, st.st_ctime) >= STALE_AFTER_S:
        return False
    return m["host"] != _host_tag() or pid_exists(int(m["pid"]))


def _report_files_only(folder: Path) -> bool:
    """Whether ``folder`` holds nothing but report files (it may be partial or empty)."""
    for e in _entries(folder):
        if e.name not in REPORT_ENTRIES:
            return False
        if e.name != "figures":
            if not e.is_file(follow_symlinks=False):
                return False
        elif not e.is_dir(follow_symlinks=False) or not all(
            f.name.endswith(".png") and f.is_file(follow_symlinks=False)
            for f in _entries(Path(e.path))
        ):
            return False
    return True


def _whole(folder: Path) -> bool:
    """Whether ``folder`` holds a whole report (its page and a readable manifest)."""
    return (folder / "index.html").is_file() and _manifest(folder) is not None


def _manifest(folder: Path) -> dict | None:
    """``folder/report.json`` as a dict, or None if absent or unreadable."""
    try:
        meta = json.loads((folder / MANIFEST).read_text())
    except (OSError, ValueError):
        return None
    return meta if isinstance(meta, dict) else None


def _entries(folder: Path) -> list[os.DirEntry]:
    with os.scandir(folder) as it:
        return list(it)


def _raise(exc: OSError) -> None:
    raise exc


@functools.cache
def _host_tag() -> str:
    return hashlib.sha1(socket.gethostname().encode()).hexdigest()[:6]


def _owner() -> str:
    """The owner part of a hidden folder's name: host tag and process id."""
    return f"{_host_tag()}-{os.getpid()}"


__all__ = ["MARKER", "PAPER_FIGURES", "Figure", "Interrupted", "build_report"]
