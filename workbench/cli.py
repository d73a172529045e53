"""Small helpers shared by the command-line entry points (the edge layer).

They turn a user error (:class:`~workbench.errors.WorkbenchError`) into one sentence on stderr
and exit code 2, and locate optional reference data.
"""

from __future__ import annotations

import functools
import os
import sys
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from workbench.errors import WorkbenchError

F = TypeVar("F", bound=Callable)


def exit_on_user_error(func: F) -> F:
    """Decorator: a WorkbenchError becomes ``error: <sentence>`` on stderr and exit code 2."""

    @functools.wraps(func)
    def wrapper(*args, **kwargs):
        try:
            return func(*args, **kwargs)
        except WorkbenchError as exc:
            print(f"error: {exc}", file=sys.stderr)
            raise SystemExit(2) from None

    return wrapper  # type: ignore[return-value]


def console():
    """A rich console at least 120 columns wide (tables stay readable when output is piped)."""
    from rich.console import Console

    con = Console()
    return con if con.is_terminal and con.width >= 120 else Console(width=max(120, con.width))


def find_shared_openfast() -> Path | None:
    """The shared OpenFAST reference runs (DLC1/DLC2 of the paper's turbine), if present.

    Looks at ``$WORKBENCH_OPENFAST_DIR``, then ``../shared/data/openfast-iea15`` relative to the
    current directory and to the repository this package lives in.
    """
    env = os.environ.get("WORKBENCH_OPENFAST_DIR")
    cands = [Path(env)] if env else []
    cands += [
        Path.cwd().parent / "shared/data/openfast-iea15",
        Path(__file__).resolve().parents[2] / "shared/data/openfast-iea15",
    ]
    for c in cands:
        if (c / "DLC1.outb").exists():
            return c
    return None
