"""What the report's tables share: channel names, a tolerant scalar, the base in words."""

from __future__ import annotations

import numpy as np
import xarray as xr

from workbench.report.select import base, describe_base

#: The paper's short names of the state channels (row labels of Tables 2 and 4).
PRETTY = {
    "PtfmSurge": "Surge",
    "PtfmSway": "Sway",
    "PtfmHeave": "Heave",
    "PtfmRoll": "Roll",
    "PtfmPitch": "Pitch",
    "PtfmYaw": "Yaw",
    "TTDspFA": "TTDspFA",
    "RotSpeed": "RotSpeed",
}


def scalar(x: object) -> float:
    """A stored value as a float, NaN where it is not a number.

    Parameters
    ----------
    x : object
        A scalar, a one-element array or DataArray.

    Returns
    -------
    float
    """
    try:
        v = float(np.asarray(x).squeeze())
    except (TypeError, ValueError):
        return float("nan")
    return v


def base_label(results: xr.Dataset) -> str:
    """The base setting of the results in words, for a table's title.

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.

    Returns
    -------
    str
        ``point `rank6```, ``model_rank 6, ...`` or ``the results``.
    """
    b = base(results)
    return describe_base(b) if b else "the results"


def sample_names(results: xr.Dataset) -> list[str]:
    """The samples of the results, as strings.

    Parameters
    ----------
    results : xarray.Dataset
        Results with a ``sample`` coordinate.

    Returns
    -------
    list of str
    """
    return [str(s) for s in np.atleast_1d(results["sample"].values)]
