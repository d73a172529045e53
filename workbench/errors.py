"""Exceptions of the workbench.

Every error a user can cause (a bad file, a bad setting, an unknown sample) is a
:class:`WorkbenchError` carrying one sentence that names the offending value and what was
expected. The command-line entry points print that sentence and exit with code 2; anything else
is a bug and keeps its traceback.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable


class WorkbenchError(ValueError):
    """A user-facing error: one clear sentence, exit code 2 on the command line."""


class DataError(WorkbenchError):
    """Bad input data: missing or corrupt file, missing channel, non-finite values, bad time."""


class ConfigError(WorkbenchError):
    """A setting outside its allowed range or of the wrong kind."""


class StorageError(WorkbenchError):
    """A file cannot be written or read back: full disk, read-only folder, damaged file."""


def close_matches(name: str, candidates: Iterable[str], n: int = 3) -> str:
    """Return a ``" (did you mean ...?)"`` suffix listing the candidates closest to ``name``.

    Parameters
    ----------
    name : str
        The name that was not found.
    candidates : iterable of str
        The names that exist.
    n : int, optional
        How many suggestions at most.

    Returns
    -------
    str
        An empty string when nothing is close, else the suffix.
    """
    cands = list(candidates)
    lower = {c.lower(): c for c in cands}
    hits = difflib.get_close_matches(name.lower(), list(lower), n=n, cutoff=0.5)
    if not hits:
        return ""
    return " (did you mean " + ", ".join(repr(lower[h]) for h in hits) + "?)"
