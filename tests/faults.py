"""Fault-injection helpers for the reliability tests (no tmpfs, no root tricks needed).

``run_cli(module, args, cwd, fault=...)`` runs a command-line entry point in a subprocess with
``tests/faultinject`` on PYTHONPATH, whose ``sitecustomize`` makes the named fault happen inside
the unchanged workbench code (see its docstring: ``enospc:N``, ``readonly:PREFIX``,
``kill:NAME:N``, ``interrupt:NAME:N``); ``run_here`` runs the same command without a fault as
``main()`` in the test process (tests/inprocess.py: the run before or after a fault, whose
process is not the point). ``snapshot(folder)`` records every file's content so a
test can assert that nothing already stored was lost or changed. ``assert_one_sentence`` checks
the promise: one line ``error: ...`` on stderr, the exit code, no traceback.
"""

from __future__ import annotations

import hashlib
import os
import subprocess
import sys
from pathlib import Path

FAULTS = Path(__file__).resolve().parent / "faultinject"


def cli_env(tmp_path: Path, fault: str = "", **extra: str) -> dict[str, str]:
    """Environment of a CLI subprocess: experiments under ``tmp_path/exp``, the fault set."""
    env = dict(os.environ, WORKBENCH_EXPERIMENTS_DIR=str(tmp_path / "exp"))
    env["PYTHONPATH"] = os.pathsep.join(
        [str(FAULTS), *([env["PYTHONPATH"]] if env.get("PYTHONPATH") else [])]
    )
    env.pop("WORKBENCH_TEST_FAULT", None)
    if fault:
        env["WORKBENCH_TEST_FAULT"] = fault
    env.update(extra)
    return env


def run_cli(
    module: str,
    args: list[str],
    tmp_path: Path,
    fault: str = "",
    timeout: float = 600,
    **extra: str,
) -> subprocess.CompletedProcess:
    """Run ``python -m module args`` in ``tmp_path`` with an injected fault."""
    return subprocess.run(
        [sys.executable, "-m", module, *map(str, args)],
        capture_output=True,
        text=True,
        env=cli_env(tmp_path, fault, **extra),
        cwd=tmp_path,
        timeout=timeout,
    )


def run_here(
    module: str, args: list[str], tmp_path: Path, monkeypatch, capfd, **extra: str
) -> subprocess.CompletedProcess:
    """``run_cli`` without a fault, as the entry point's ``main()`` in this process."""
    import importlib

    from inprocess import run_main

    name = f"{module}.__main__" if module in ("workbench", "workbench.tune") else module
    main = importlib.import_module(name).main
    env = {"WORKBENCH_EXPERIMENTS_DIR": str(tmp_path / "exp"), **extra}
    return run_main(main, module, args, tmp_path, monkeypatch, capfd, **env)


def assert_one_sentence(p: subprocess.CompletedProcess, code: int = 2, match: str = "") -> str:
    """The promise: exit ``code``, one ``error: ...`` line on stderr, no traceback."""
    assert p.returncode == code, (p.returncode, p.stdout[-2000:], p.stderr[-4000:])
    assert "Traceback" not in p.stderr, p.stderr[-4000:]
    lines = [ln for ln in p.stderr.splitlines() if ln.startswith("error: ")]
    assert len(lines) == 1, p.stderr[-4000:]
    assert match.lower() in lines[0].lower(), lines[0]
    return lines[0]


def snapshot(folder: Path) -> dict[str, str]:
    """Relative path -> SHA-256 of every file below ``folder`` (hidden files included)."""
    folder = Path(folder)
    out = {}
    for p in sorted(folder.rglob("*")):
        if p.is_file():
            out[str(p.relative_to(folder))] = hashlib.sha256(p.read_bytes()).hexdigest()
    return out


def leftovers(folder: Path) -> list[str]:
    """Temporary files or folders (``.<name>.*.tmp``, ``.<name>.*``) left below ``folder``."""
    return sorted(
        str(p.relative_to(folder))
        for p in Path(folder).rglob(".*")
        if p.name.endswith(".tmp") or (p.is_dir() and p.name not in (".hydra", ".store"))
    )
