"""The signal schema of method.md section 1: 16 states, 2 inputs, their names, units and roles.

States are in blocked order: the eight displacement-like channels (OpenFAST names) followed by
the time derivative of each, named ``<channel>_dot``. Measurements of a state are named
``<state>_meas``. Every variable of a record carries CF ``units`` and ``long_name`` attributes
and a ``role`` attribute (``state``, ``input``, ``measurement`` or ``auxiliary``).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
import xarray as xr

from workbench.errors import DataError, close_matches

#: Sampling rate of every record handed to the models (method.md: dt = 0.025 s).
FS_HZ = 40.0
DT = 1.0 / FS_HZ

#: The eight displacement-like channels, OpenFAST names, in method.md order.
DISPLACEMENTS: tuple[str, ...] = (
    "PtfmSurge",
    "PtfmSway",
    "PtfmHeave",
    "PtfmRoll",
    "PtfmPitch",
    "PtfmYaw",
    "TTDspFA",
    "RotSpeed",
)
#: The 16 states: displacements then their time derivatives (blocked order).
STATES: tuple[str, ...] = DISPLACEMENTS + tuple(f"{n}_dot" for n in DISPLACEMENTS)
#: The two inputs: wave elevation at the platform origin and hub-height wind speed.
INPUTS: tuple[str, ...] = ("Wave1Elev", "Wind1VelX")

_BASE_UNITS = {
    "PtfmSurge": "m",
    "PtfmSway": "m",
    "PtfmHeave": "m",
    "PtfmRoll": "deg",
    "PtfmPitch": "deg",
    "PtfmYaw": "deg",
    "TTDspFA": "m",
    "RotSpeed": "rpm",
    "Wave1Elev": "m",
    "Wind1VelX": "m/s",
}
_BASE_LONG = {
    "PtfmSurge": "platform surge displacement",
    "PtfmSway": "platform sway displacement",
    "PtfmHeave": "platform heave displacement",
    "PtfmRoll": "platform roll angle",
    "PtfmPitch": "platform pitch angle",
    "PtfmYaw": "platform yaw angle",
    "TTDspFA": "tower-top fore-aft deflection",
    "RotSpeed": "rotor speed",
    "Wave1Elev": "wave elevation at the platform reference point",
    "Wind1VelX": "hub-height longitudinal wind speed",
}

#: Auxiliary channels a source may add (not part of the method's state), with units.
AUXILIARY: dict[str, tuple[str, str]] = {
    "BldPitch1": ("deg", "blade collective pitch angle"),
    "GenTq": ("kN m", "generator torque"),
    "RotThrust": ("kN", "aerodynamic rotor thrust"),
    "GenPwr": ("kW", "electrical generator power"),
    "RtVAvgxh": ("m/s", "rotor-relative longitudinal wind at the hub"),
}


def units(name: str) -> str:
    """Physical unit of a state, input or auxiliary channel (CF ``units`` string)."""
    if name.endswith("_meas"):
        name = name[: -len("_meas")]
    if name.endswith("_dot"):
        return f"{_BASE_UNITS[name[:-4]]}/s"
    if name in AUXILIARY:
        return AUXILIARY[name][0]
    return _BASE_UNITS[name]


def long_name(name: str) -> str:
    """Human-readable CF ``long_name`` of a channel."""
    if name.endswith("_meas"):
        return "measured " + long_name(name[: -len("_meas")])
    if name.endswith("_dot"):
        return "rate of " + _BASE_LONG[name[:-4]]
    if name in AUXILIARY:
        return AUXILIARY[name][1]
    return _BASE_LONG[name]


def measurement_name(state: str) -> str:
    """Name of the measurement variable of a state (``<state>_meas``)."""
    return f"{state}_meas"


def state_matrix(ds: xr.Dataset, kind: str = "truth", names: Sequence[str] = STATES) -> np.ndarray:
    """Stack states of a record into an (N, n) float array.

    Parameters
    ----------
    ds : xarray.Dataset
        A record or segment from :func:`workbench.data.load_sample`.
    kind : {"truth", "measurement"}
        The clean states or their noisy measurements (NaN where a sensor dropped out or the
        state is not measured).
    names : sequence of str
        Which states, in which order (default: all 16 of method.md).

    Returns
    -------
    numpy.ndarray
        Array of shape (time, len(names)) in physical units.
    """
    if kind not in ("truth", "measurement"):
        raise DataError(f"kind must be 'truth' or 'measurement', got {kind!r}.")
    out = np.empty((ds.sizes["time"], len(names)))
    for j, n in enumerate(names):
        var = measurement_name(n) if kind == "measurement" else n
        if var not in ds:
            if kind == "measurement" and n in ds:
                out[:, j] = np.nan  # state not measured by this sensor layout
                continue
            raise DataError(
                f"the dataset has no variable {var!r}{close_matches(var, ds.data_vars)}."
            )
        out[:, j] = ds[var].values
    return out


def input_matrix(ds: xr.Dataset) -> np.ndarray:
    """Stack the two inputs (wave elevation, hub wind) into an (N, 2) array."""
    return np.column_stack([ds[n].values for n in INPUTS])


def make_record(
    time: np.ndarray,
    channels: Mapping[str, np.ndarray],
    attrs: Mapping[str, object],
    channel_attrs: Mapping[str, Mapping[str, object]] | None = None,
) -> xr.Dataset:
    """Build a self-describing record dataset from arrays.

    Parameters
    ----------
    time : numpy.ndarray
        Time in seconds, uniformly spaced at :data:`DT`.
    channels : mapping of str to numpy.ndarray
        Every state of :data:`STATES` and input of :data:`INPUTS` (physical units), plus any
        auxiliary channels of :data:`AUXILIARY`.
    attrs : mapping
        Dataset attributes (source, DLC, seeds, generator version, ...).
    channel_attrs : mapping, optional
        Extra attributes per channel (e.g. how a derivative was obtained).

    Returns
    -------
    xarray.Dataset
        The record, validated by :func:`validate_record`.
    """
    data_vars = {}
    for name, values in channels.items():
        role = "state" if name in STATES else "input" if name in INPUTS else "auxiliary"
        a = {"units": units(name), "long_name": long_name(name), "role": role}
        if channel_attrs and name in channel_attrs:
            a.update(channel_attrs[name])
        data_vars[name] = ("time", np.asarray(values, dtype=float), a)
    ds = xr.Dataset(
        data_vars,
        coords={
            "time": (
                "time",
                np.asarray(time, float),
                {"units": "s", "long_name": "simulation time", "standard_name": "time"},
            )
        },
        attrs=dict(attrs),
    )
    ds.attrs.setdefault("Conventions", "CF-1.10")
    ds.attrs.setdefault("dt", DT)
    validate_record(ds)
    return ds


def validate_record(ds: xr.Dataset, where: str = "the record") -> None:
    """Check that a record has every state and input, finite values and a uniform 40 Hz time.

    Parameters
    ----------
    ds : xarray.Dataset
        The record.
    where : str
        How to name the record in error messages.

    Raises
    ------
    DataError
        Naming the first problem found.
    """
    for name in STATES + INPUTS:
        if name not in ds:
            raise DataError(f"{where} has no channel {name!r}{close_matches(name, ds.data_vars)}.")
        v = ds[name].values
        bad = ~np.isfinite(v)
        if bad.any():
            i = int(np.argmax(bad))
            raise DataError(
                f"{where} has {int(bad.sum())} non-finite value(s) in {name!r}, the first at "
                f"t = {float(ds.time.values[i]):.3f} s; expected finite numbers."
            )
    t = ds["time"].values
    if t.size < 2:
        raise DataError(f"{where} has {t.size} sample(s); expected a time series.")
    dt = np.diff(t)
    if not np.all(dt > 0):
        i = int(np.argmax(dt <= 0))
        raise DataError(
            f"{where} has a time vector that is not increasing at t = {t[i]:.6g} s; "
            "expected strictly increasing time."
        )
    if np.abs(dt - DT).max() > 1e-6:
        raise DataError(
            f"{where} has time steps between {dt.min():.6g} and {dt.max():.6g} s; expected a "
            f"uniform {DT} s (40 Hz) grid."
        )
