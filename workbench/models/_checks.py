"""Argument checks shared by the identification routines (one clear sentence each)."""

from __future__ import annotations

import numbers

import numpy as np

from workbench.data.schema import STATES
from workbench.errors import ConfigError, DataError


def as_snapshots(x: object, name: str = "snapshots", min_cols: int = 2) -> np.ndarray:
    """A finite 2-D float array with snapshots as columns, shape (n, N).

    A (N, 16) array with N > 16 is refused: it is a samples-first record (the layout of
    :func:`workbench.data.state_matrix`) passed without its transpose, which would otherwise be
    fitted silently as N "states" over 16 snapshots.
    """
    a = np.asarray(x, dtype=float)
    if a.ndim != 2:
        raise DataError(f"{name} must be a 2-D array (states x snapshots), got shape {a.shape}.")
    if a.shape[1] == len(STATES) and a.shape[0] > a.shape[1]:  # a samples-first (N, 16) record
        raise DataError(
            f"{name} has shape {a.shape}: that looks like a record of {a.shape[0]} samples x "
            f"{len(STATES)} states (state_matrix's layout); identification expects states x "
            "snapshots: pass its transpose (X.T)."
        )
    if a.shape[1] < min_cols:
        raise DataError(f"{name} has {a.shape[1]} snapshot(s); at least {min_cols} are needed.")
    bad = ~np.isfinite(a)
    if bad.any():
        i, j = (int(v[0]) for v in np.nonzero(bad))
        raise DataError(
            f"{name} has {int(bad.sum())} non-finite value(s), the first at row {i}, "
            f"snapshot {j}; expected finite numbers."
        )
    return a


def check_rank(rank: object, n: int, what: str = "state") -> int | float:
    """An integer rank in [1, n] or an energy fraction in (0, 1)."""
    if isinstance(rank, bool):
        raise ConfigError(f"rank must be an integer or an energy fraction in (0, 1), got {rank!r}.")
    if isinstance(rank, numbers.Integral):
        r = int(rank)
        if r < 1:
            raise ConfigError(f"rank must be at least 1, got {r}.")
        if r > n:
            raise ConfigError(
                f"rank {r} is larger than the {what} dimension {n}; expected 1 <= rank <= {n}."
            )
        return r
    if isinstance(rank, numbers.Real) and 0 < float(rank) < 1:
        return float(rank)
    raise ConfigError(
        f"rank must be an integer >= 1 or an energy fraction in (0, 1), got {rank!r}."
    )


def check_dt(dt: object) -> float:
    """A positive, finite sampling interval."""
    try:
        v = float(dt)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}.") from None
    if not (v > 0 and np.isfinite(v)):
        raise ConfigError(f"dt must be a positive number of seconds, got {dt!r}.")
    return v


def check_inputs(x: np.ndarray, u: object) -> np.ndarray:
    """The inputs u_1 .. u_(N-1) as a 2-D (m, N - 1) float array, or one DataError naming the shape.

    Parameters
    ----------
    x : numpy.ndarray
        (n, N) snapshots.
    u : array_like
        (m, N - 1) or (m, N) inputs; a 1-D array is one input.

    Returns
    -------
    numpy.ndarray
    """
    ua = np.asarray(u, dtype=float)
    if ua.ndim == 1:
        ua = ua[None, :]
    if ua.ndim != 2:
        raise DataError(f"inputs must be a 2-D array (inputs x snapshots), got shape {ua.shape}.")
    if ua.shape[1] not in (x.shape[1] - 1, x.shape[1]):
        raise DataError(
            f"inputs have {ua.shape[1]} columns for {x.shape[1]} snapshots; expected "
            f"{x.shape[1] - 1} (u_1..u_(N-1)) or {x.shape[1]}."
        )
    ua = ua[:, : x.shape[1] - 1]
    if not np.all(np.isfinite(ua)):
        raise DataError("inputs contain non-finite values; expected finite numbers.")
    return ua
