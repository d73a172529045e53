"""A command-line entry point run in the test process, as its command would run it.

A check of what a command prints and returns on bad input need not start an interpreter and
import the numerical stack again (about a second each): ``run_main(main, prog, args, ...)``
calls the entry point's ``main()`` with the ``sys.argv``, environment and working folder that
``python -m prog args`` would get, and returns a ``subprocess.CompletedProcess`` as
``subprocess.run`` does (fd-level stdout and stderr, ``SystemExit`` as the exit code). Warnings
that a fresh interpreter would print (Python's default filters: deprecations, import and
resource warnings hidden) are added to stderr, so a stray warning still breaks "one line on
stderr". What ``main()`` leaves behind in the process is undone: the logging handlers Hydra
adds when a job starts (a console handler and one writing into the job folder), the variables
``workbench.config.run_hydra_app`` sets, the working folder and ``sys.argv``. Every entry point
keeps tests that run it as a real command (tests/test_cli.py, tests/test_reliability*.py).

A module fixture (a study, a sweep that several tests read) has neither ``monkeypatch`` nor
``capfd``: ``run_main_once(main, prog, args, cwd, **env)`` does the same with a monkeypatch
context of its own and Python-level capture of ``sys.stdout`` / ``sys.stderr`` (what the entry
points, Rich and Hydra's log handlers print; not what C libraries write to the descriptors).
"""

from __future__ import annotations

import contextlib
import io
import logging
import os
import subprocess
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

import pytest

#: Environment variables ``run_hydra_app`` sets for the processes it starts.
_SET_BY_MAIN = ("WORKBENCH_LAUNCH_ID", "PYTHONWARNINGS", "HYDRA_FULL_ERROR")
#: Warning categories a fresh interpreter does not print (outside ``__main__``).
_HIDDEN = (DeprecationWarning, PendingDeprecationWarning, ImportWarning, ResourceWarning)


def run_main(
    main: Callable[[], int],
    prog: str,
    args: list,
    cwd: Path,
    monkeypatch,
    capfd,
    **env: str,
) -> subprocess.CompletedProcess:
    """``python -m prog args`` in ``cwd`` with ``env`` added, run as ``main()`` in this process."""
    return _run(main, prog, args, cwd, monkeypatch, _FdOutput(capfd), env)


def run_main_once(
    main: Callable[[], int], prog: str, args: list, cwd: Path, **env: str
) -> subprocess.CompletedProcess:
    """:func:`run_main` for a module fixture: its own monkeypatch, Python-level capture."""
    with pytest.MonkeyPatch.context() as monkeypatch:
        return _run(main, prog, args, cwd, monkeypatch, _SysOutput(), env)


class _FdOutput:
    """What the process writes to its descriptors 1 and 2 (pytest's ``capfd``)."""

    def __init__(self, capfd) -> None:
        self.capfd = capfd

    @contextlib.contextmanager
    def capturing(self):
        self.capfd.readouterr()
        yield

    def read(self) -> tuple[str, str]:
        return self.capfd.readouterr()


class _SysOutput:
    """What is written to ``sys.stdout`` and ``sys.stderr``."""

    def __init__(self) -> None:
        self.out, self.err = io.StringIO(), io.StringIO()

    @contextlib.contextmanager
    def capturing(self):
        with contextlib.redirect_stdout(self.out), contextlib.redirect_stderr(self.err):
            yield

    def read(self) -> tuple[str, str]:
        return self.out.getvalue(), self.err.getvalue()


def _run(main, prog, args, cwd, monkeypatch, output, env) -> subprocess.CompletedProcess:
    argv = [str(a) for a in args]
    monkeypatch.chdir(cwd)
    monkeypatch.setattr(sys, "argv", [prog, *argv])
    for name in _SET_BY_MAIN:  # restored (or removed again) when the test ends
        if name in os.environ:
            monkeypatch.setenv(name, os.environ[name])
        else:
            monkeypatch.setenv(name, "")
            monkeypatch.delenv(name)
    for name, value in env.items():
        monkeypatch.setenv(name, value)
    root = logging.getLogger()
    handlers, level = list(root.handlers), root.level
    with output.capturing(), warnings.catch_warnings(record=True) as caught:
        warnings.resetwarnings()
        warnings.simplefilter("default")
        for category in _HIDDEN:
            warnings.simplefilter("ignore", category)
        try:
            code = main()
        except SystemExit as exc:
            code = exc.code if isinstance(exc.code, int) else (0 if exc.code is None else 1)
            if isinstance(exc.code, str):
                print(exc.code, file=sys.stderr)
        finally:
            for h in [h for h in root.handlers if h not in handlers]:
                root.removeHandler(h)
                h.close()
            root.setLevel(level)
    out, err = output.read()
    err += "".join(
        warnings.formatwarning(w.message, w.category, w.filename, w.lineno, w.line) for w in caught
    )
    return subprocess.CompletedProcess([prog, *argv], code, out, err)
