"""Picking settings out of stored results: the base point, one-setting sensitivities.

The paper sweep (``+sweep=paper``) has a ``point`` dimension whose points carry their settings
as ``run_<setting>`` variables; a plain sweep (``+sweep=rank``) has a dimension per swept key
(``model_rank``). Both are handled: :func:`sensitivity` returns, for one setting, the selectors
of the results that differ from the base only in that setting.
"""

from __future__ import annotations

import numpy as np
import xarray as xr

#: Settings of a sensitivity, their ``run_*`` variable, and the dims of a plain sweep.
SETTINGS = {
    "rank": ("run_rank", ("model_rank",)),
    "window": ("run_window", ("model_window",)),
    "alpha": ("run_alpha", ("filter_alpha",)),
    "threshold": ("run_refresh", ("filter_threshold_k", "model_refresh")),
}
#: ``run_*`` settings that must equal the base's for a point to enter a sensitivity.
_SAME = (
    "run_rank",
    "run_window",
    "run_alpha",
    "run_threshold_k",
    "run_refresh",
    "run_protocol",
    "run_model",
    "run_method",
    "run_primary",
    "run_noise",
    "run_data",
)
LABELS = {
    "measure": "Measure",
    "dmd_prior": "DMD prior",
    "kf": "KF",
    "stf": "STF",
    "sage_husa": "Sage-Husa",
    "astkf": "ASTKF",
    "adaptive": "adaptive (ML noise scales)",
    "rts": "RTS (smoother)",
    "physics_kf": "physics KF",
    "physics_oracle": "physics oracle (not causal)",
    "kinematic_kf": "kinematic KF (no model)",
    "random_walk_kf": "random-walk KF (no model)",
    "lowpass": "causal low-pass (no model)",
}


def primary(results: xr.Dataset) -> str:
    """The primary filter of the results (``astkf`` in the paper set-up)."""
    return str(results.attrs.get("primary_filter", "astkf"))


def base_point(results: xr.Dataset) -> str | None:
    """The reference setting: point ``rank6`` of the paper sweep (None without a point dim)."""
    if "point" not in results.dims:
        return None
    pts = [str(p) for p in results["point"].values]
    return "rank6" if "rank6" in pts else pts[0]


def at(results: xr.Dataset, sel: dict | None) -> xr.Dataset:
    """The results at a selector, other swept dimensions at their first value.

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.
    sel : dict or None
        Selector (``{}`` or None: the results as they are).

    Returns
    -------
    xarray.Dataset
    """
    ds = results.sel(sel) if sel else results
    extra = [d for d in swept_dims(results) if d in ds.dims]
    return ds.isel({d: 0 for d in extra}) if extra else ds


def swept_dims(results: xr.Dataset) -> list[str]:
    """The swept dimensions of combined results (``swept_dims`` attribute; ``point``)."""
    import json

    try:
        dims = list(json.loads(results.attrs.get("swept_dims", "[]")))
    except ValueError:
        dims = []
    return [d for d in dims if d in results.dims]


#: The paper's setting on each axis a sweep may vary: the base point of the report.
PAPER_SETTING = {
    "model_rank": 6,
    "model_window": 100,
    "filter_alpha": 0.05,
    "filter_threshold_k": 3.0,
    "protocol": "measurement",
}


def base(results: xr.Dataset) -> dict:
    """Selector of the base setting: point ``rank6``, else the paper's value on every swept axis.

    A swept axis without the paper's value stays at its first value (:func:`at`).
    """
    p = base_point(results)
    if p is not None:
        return {"point": p}
    sel = {}
    for d in swept_dims(results):
        want = PAPER_SETTING.get(d)
        vals = list(results[d].values) if d in results.coords else []
        hit = [v for v in vals if _same_value(v, want)] if want is not None else []
        if hit:
            sel[d] = hit[0]
    return sel


def describe_base(sel: dict) -> str:
    """A base selector in words: ``point `rank6``` or ``model_rank 6, ...``."""
    if "point" in sel:
        return f"point `{sel['point']}`"
    return ", ".join(f"{k} {_plain(v)}" for k, v in sel.items()) or "the results as stored"


def _plain(v) -> str:
    return str(v.item() if hasattr(v, "item") else v)


def _same_value(v, want) -> bool:
    try:
        return abs(float(v) - float(want)) < 1e-9
    except (TypeError, ValueError):
        return str(v) == str(want)


def setting(results: xr.Dataset, sel: dict, name: str) -> str:
    """A ``run_<name>`` setting of the results at a selector.

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results (combined: with ``run_*`` variables).
    sel : dict
        Selector.
    name : str
        Setting name (``rank``, ``protocol``, ``git_commit``, ...).

    Returns
    -------
    str
        '' if not recorded.
    """
    var = f"run_{name}"
    if var not in results:
        return ""
    v = results[var]
    v = v.sel({k: s for k, s in sel.items() if k in v.dims})
    v = v.isel({d: 0 for d in v.dims})
    return str(v.item())


def points_with(results: xr.Dataset, **settings: str) -> list[str]:
    """Points of the paper sweep whose ``run_*`` settings equal the given ones."""
    if "point" not in results.dims:
        return []
    out = []
    for p in results["point"].values:
        if all(setting(results, {"point": p}, k) == str(v) for k, v in settings.items()):
            out.append(str(p))
    return out


def sensitivity(results: xr.Dataset, name: str) -> list[tuple[str, dict]]:
    """(label, selector) of the results that differ from the base only in one setting.

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.
    name : {"rank", "window", "alpha", "threshold"}
        The setting.

    Returns
    -------
    list of (str, dict)
        Sorted by the setting's value; empty when the results do not vary it.
    """
    var, dims = SETTINGS[name]
    for d in dims:  # a plain sweep over the setting
        if d in results.dims and results.sizes[d] > 1:
            vals = list(results[d].values)
            return [(f"{_short(d)} {v}", {d: v}) for v in vals]
    if "point" not in results.dims:
        return []
    b = base(results)
    ref = {k: setting(results, b, k[4:]) for k in _SAME if k in results}
    out = []
    for p in results["point"].values:
        s = {"point": str(p)}
        mine = {k: setting(results, s, k[4:]) for k in ref}
        differ = [k for k in ref if mine[k] != ref[k]]
        allowed = {var} | ({"run_threshold_k"} if name == "threshold" else set())
        if set(differ) <= allowed and (differ or s == b):
            out.append((_label(name, mine), s))
    return sorted(out, key=lambda t: _sort_key(name, t[0]))


def _label(name: str, mine: dict) -> str:
    if name == "threshold":
        if mine.get("run_refresh") == "threshold":
            return f"threshold k = {mine.get('run_threshold_k')}"
        rule = mine.get("run_refresh")
        return "refresh every step" if rule == "every" else f"refresh {rule}"
    return f"{name} {mine.get(SETTINGS[name][0])}"


def _short(dim: str) -> str:
    return dim.split("_", 1)[-1]


def _sort_key(name: str, label: str) -> tuple:
    tail = label.rsplit(" ", 1)[-1]
    try:
        return (0, float(tail), label)
    except ValueError:
        return (1, 0.0, label)


def overall(
    results: xr.Dataset, sel: dict | None, estimator: str, group: str = "displacements"
) -> xr.DataArray:
    """Overall RMSE per sample of one estimator at a selector (samples without a value dropped).

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.
    sel : dict or None
        Selector (:func:`sensitivity`, :func:`base`).
    estimator : str
        Estimator name.
    group : {"displacements", "all"}
        8 displacement channels or all 16 states.

    Returns
    -------
    xarray.DataArray
        Along ``sample``.
    """
    ds = at(results, sel)
    da = ds["rmse_overall"].sel(estimator=estimator, group=group)
    if "sample" not in da.dims:
        da = da.expand_dims(sample=[str(ds["sample"].values)])
    return da.where(np.isfinite(da), drop=True)


def common_samples(results: xr.Dataset, sels: list[dict], estimator: str) -> list[str]:
    """Samples with a finite overall RMSE of ``estimator`` at every selector (matrix order).

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.
    sels : list of dict
        Selectors.
    estimator : str
        Estimator name.

    Returns
    -------
    list of str
    """
    sets = [set(map(str, overall(results, s, estimator)["sample"].values)) for s in sels]
    if not sets:
        return []
    keep = set.intersection(*sets)
    return [str(s) for s in np.atleast_1d(results["sample"].values) if str(s) in keep]


def sample_meta(results: xr.Dataset, sample: str) -> dict:
    """What the report says about a sample, from the results themselves where they hold it.

    Results of your own runs carry their group (``dlc``), segment and window as coordinates;
    the paper's samples add the paper's window statistics. Works in a process where the
    catalogue of the runs is not active (the report reads files only).

    Parameters
    ----------
    results : xarray.Dataset
        Estimation results.
    sample : str
        Sample id.

    Returns
    -------
    dict
        ``dlc``, ``segment``, ``t_start``, ``t_end``, ``paper`` (the paper's statistics, {} for
        your own runs) and ``is_paper``.
    """
    from workbench.data.cases import paper_catalogue

    own = results.attrs.get("catalogue", "paper") != "paper"
    smp = None if own else paper_catalogue().samples.get(sample)

    def coord(name):
        if name in results.coords and "sample" in results[name].dims:
            return results[name].sel(sample=sample).values.item()
        return None

    return {
        "dlc": str(coord("dlc") or (smp.dlc if smp else "")),
        "segment": str(coord("segment") or (smp.segment if smp else "")),
        "t_start": float(coord("segment_start_s") or (smp.t_start if smp else float("nan"))),
        "t_end": float(coord("segment_end_s") or (smp.t_end if smp else float("nan"))),
        "paper": dict(smp.paper) if smp else {},
        "is_paper": smp is not None,
    }


def stored_attr(ds: xr.Dataset, name: str, kind: type, default: object) -> object:
    """A structured attribute of an analysis (a dict or a list), ``default`` if absent.

    Stored as JSON; analyses written by earlier versions stored a Python literal of the same
    value, which is read too (a plain literal, never evaluated as code), so an older
    ``analysis.nc`` gives the same report.

    Parameters
    ----------
    ds : xarray.Dataset
        The analysis.
    name : str
        Attribute name.
    kind : {dict, list}
        The type the value must have.
    default : dict or list
        Returned when the attribute is absent.

    Returns
    -------
    dict or list

    Raises
    ------
    DataError
        If the attribute is neither JSON nor a literal of ``kind`` (a damaged file: the figures
        would silently fall back to defaults).
    """
    import ast
    import json

    from workbench.errors import DataError

    if name not in ds.attrs:
        return default
    text = str(ds.attrs[name])
    try:
        out = json.loads(text)
    except ValueError:
        try:
            out = ast.literal_eval(text)
        except (ValueError, SyntaxError):
            raise DataError(
                f"the analysis input's {name} attribute is unreadable; rerun "
                "`python -m workbench +point=figures`."
            ) from None
    if not isinstance(out, kind):
        raise DataError(f"the analysis input's {name} attribute is not a {kind.__name__}.")
    return out


def analysis_settings(ds: xr.Dataset) -> dict:
    """The analysis settings (``AnalysisConfig`` as stored, :func:`stored_attr`).

    A setting the file does not record (an analysis written by another version) is
    :class:`~workbench.analysis.AnalysisConfig`'s default. Windows come back as lists
    ``[start, end]``.
    """
    from dataclasses import asdict

    from workbench.analysis import AnalysisConfig

    out = {**asdict(AnalysisConfig()), **stored_attr(ds, "settings", dict, {})}
    return {k: list(v) if isinstance(v, tuple) else v for k, v in out.items()}
