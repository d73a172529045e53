"""One model type for every identification: x_{k+1} = A x_k + B u_k (method.md §4, §5).

Every identification routine returns an object that satisfies :class:`LinearModel`: a discrete
linear model with the transition matrix ``A`` (n, n), the input matrix ``B`` (n, m), the step
``dt`` and the dimensions ``n`` and ``m``.

* :class:`~workbench.models.dmdc.DMDcModel` is the concrete result of every input-driven
  identification: :func:`~workbench.models.dmdc.fit_dmdc` (``ls``, ``proctor``),
  :func:`~workbench.models.robust.fit_robust` (``bcls``, ``iv``, ``tls``, ``ls``; with the
  kinematic structure and the stabilisation) and each window of the W-DMD,
  :meth:`~workbench.models.windowed.WindowedModels.model`.
* :class:`~workbench.models.dmd.DMDResult` and its delay-embedded form
  :class:`~workbench.models.hankel.HankelDMDResult` are autonomous (m = 0, ``B`` an (n, 0)
  array): ``A`` is the real full operator Phi Lambda Phi^+ in their coordinates (the embedded
  state for Hankel DMD).

The multi-step forecast :func:`predict` and the one-step :func:`residuals` are written once,
here, for any of them.
"""

from __future__ import annotations

import numbers
from typing import Protocol, runtime_checkable

import numpy as np

from workbench.errors import ConfigError, DataError
from workbench.models._checks import as_snapshots, check_inputs


@runtime_checkable
class LinearModel(Protocol):
    """A discrete linear model x_{k+1} = A x_k + B u_k (method.md §4).

    Attributes
    ----------
    A : numpy.ndarray
        (n, n) transition matrix.
    B : numpy.ndarray
        (n, m) input matrix ((n, 0) for an autonomous model).
    dt : float
        Sampling interval, s.
    n, m : int
        State and input dimensions.
    """

    @property
    def A(self) -> np.ndarray:
        """(n, n) transition matrix."""
        ...

    @property
    def B(self) -> np.ndarray:
        """(n, m) input matrix."""
        ...

    @property
    def dt(self) -> float:
        """Sampling interval, s."""
        ...

    @property
    def n(self) -> int:
        """State dimension."""
        ...

    @property
    def m(self) -> int:
        """Input dimension."""
        ...


def _forecast_inputs(model: LinearModel, inputs: object, steps: object) -> np.ndarray | None:
    """The (m, K) inputs of a forecast (None for an autonomous one), or one clear error."""
    if steps is not None and (
        isinstance(steps, bool) or not isinstance(steps, numbers.Integral) or steps < 0
    ):
        raise ConfigError(f"steps must be a non-negative integer, got {steps!r}.")
    if inputs is None:
        if model.m:
            raise DataError(
                f"the model has {model.m} inputs; pass the future inputs as an (m, K) array."
            )
        if steps is None:
            raise ConfigError("an autonomous model needs the number of steps to forecast.")
        return None
    u = np.asarray(inputs, float)
    if u.ndim == 1:
        u = u[None, :]
    if u.ndim != 2 or u.shape[0] != model.m:
        raise DataError(
            f"inputs have shape {u.shape}; the model has {model.m} inputs: expected (m, K)."
        )
    if steps is not None and int(steps) != u.shape[1]:
        raise DataError(f"{u.shape[1]} input columns for {int(steps)} steps; expected equal.")
    return u


def predict(
    model: LinearModel,
    x0: np.ndarray,
    inputs: np.ndarray | None = None,
    steps: int | None = None,
) -> np.ndarray:
    """Free-run forecast x_{k+1} = A x_k + B u_k from any initial state (method.md §4).

    Parameters
    ----------
    model : LinearModel
        Any identified model (``A``, ``B``, ``n``, ``m``).
    x0 : numpy.ndarray
        (n,) initial state.
    inputs : numpy.ndarray, optional
        (m, K) future inputs u_0 .. u_(K-1): K steps (a 1-D array is one input). Required when
        the model has inputs.
    steps : int, optional
        Number of steps K of an autonomous model (m = 0); with ``inputs``, it must equal their
        number of columns.

    Returns
    -------
    numpy.ndarray
        (n, K + 1): x_0 .. x_K.

    Raises
    ------
    DataError
        x0 or the inputs do not match the model's dimensions.
    ConfigError
        ``steps`` is not a non-negative integer, or missing for an autonomous model.
    """
    x0 = np.asarray(x0, float).ravel()
    if x0.size != model.n:
        raise DataError(f"x0 has {x0.size} entries; the model has {model.n} states.")
    u = _forecast_inputs(model, inputs, steps)
    n_steps = int(steps) if u is None else u.shape[1]
    out = np.empty((model.n, n_steps + 1))
    out[:, 0] = x0
    a = model.A
    if u is None or model.m == 0:
        for k in range(n_steps):
            out[:, k + 1] = a @ out[:, k]
        return out
    bu = model.B @ u
    for k in range(n_steps):
        out[:, k + 1] = a @ out[:, k] + bu[:, k]
    return out


def residuals(
    model: LinearModel, snapshots: np.ndarray, inputs: np.ndarray | None = None
) -> np.ndarray:
    """One-step residuals r_k = x_{k+1} - (A x_k + B u_k) of a record (method.md §4).

    Parameters
    ----------
    model : LinearModel
        Any identified model.
    snapshots : numpy.ndarray
        (n, N) states.
    inputs : numpy.ndarray, optional
        (m, N-1) inputs (an (m, N) array is accepted; its last column is unused); required
        when the model has inputs.

    Returns
    -------
    numpy.ndarray
        (n, N - 1) residuals (their covariance is the default Q0 of the filter).
    """
    x = as_snapshots(snapshots)
    if x.shape[0] != model.n:
        raise DataError(f"snapshots have {x.shape[0]} states; the model has {model.n}.")
    if inputs is None:
        if model.m:
            raise DataError(f"the model has {model.m} inputs; pass them as an (m, N-1) array.")
        return x[:, 1:] - model.A @ x[:, :-1]
    u = check_inputs(x, inputs)
    if u.shape[0] != model.m:
        raise DataError(f"inputs have {u.shape[0]} rows; the model has {model.m} inputs.")
    return x[:, 1:] - (model.A @ x[:, :-1] + model.B @ u)
