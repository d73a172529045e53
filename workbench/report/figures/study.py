"""Figures of the Optuna study of the filter settings (trials.nc of ``python -m workbench.tune``).

The objective against the trial number (:func:`study_history`) and against each tuned parameter
(:func:`study_params`), and copies of the study's own Optuna PNGs (:func:`study_plots`, not a
registered figure: it returns a list).
"""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import numpy as np
import xarray as xr

from workbench.report.document import Figure
from workbench.report.figures.common import Skip, figure, new_figure, save
from workbench.report.inputs import Inputs

#: What to run for a missing study (the end of a skip sentence).
RUN_STUDY = "run `python -m workbench.tune` and pass its trials.nc"
#: Optuna plots the report leaves out: the parallel-coordinate plot is unreadable at report
#: size and the pruner's intermediate values are one unlabelled line per trial (the study's
#: own tables and the optimisation history say the same better); Optuna's history duplicates
#: our study_history (which also marks the pruned trials and the defaults). They stay in the
#: study folder.
LEFT_OUT = frozenset({"parallel", "intermediate", "history"})  # history: study_history
_OPTUNA = {
    "history": "optimization history (`plot_optimization_history`)",
    "importances": "hyperparameter importances (`plot_param_importances`, fANOVA)",
    "parallel": "parallel-coordinate plot (`plot_parallel_coordinate`)",
    "contour": "contour of the two most important parameters (`plot_contour`)",
    "intermediate": "intermediate values of the pruner (`plot_intermediate_values`)",
    "pareto": "Pareto front (`plot_pareto_front`)",
}


def _study(inputs: Inputs) -> xr.Dataset:
    ds = inputs.study
    if ds is None:
        raise Skip(f"needs an Optuna study export: {RUN_STUDY}.")
    if not [v for v in ds.data_vars if str(v).startswith("objective_")]:
        raise Skip(f"the study export holds no objective: {RUN_STUDY}.")
    return ds


def _directions(ds: xr.Dataset) -> list[str]:
    try:
        return [str(d).upper() for d in json.loads(str(ds.attrs.get("directions", "[]")))]
    except json.JSONDecodeError:
        return []


@figure("study_history")
def study_history(inputs: Inputs, out_dir: Path) -> Figure:
    """Objective against the trial number (best so far, pruned trials marked)."""
    ds = _study(inputs)
    objs = [str(v) for v in ds.data_vars if str(v).startswith("objective_")]
    dirs = _directions(ds) or ["MINIMIZE"] * len(objs)
    state = np.asarray(ds["state"].values).astype(str) if "state" in ds else None
    trial = ds["trial"].values
    fig, ax = new_figure(len(objs), 1, (8, 3.8 * len(objs) + 0.3), sharex=True)
    for a, name, d in zip(ax[:, 0], objs, dirs, strict=False):
        v = ds[name].values.astype(float)
        done = state == "COMPLETE" if state is not None else np.isfinite(v)
        pruned = state == "PRUNED" if state is not None else np.zeros_like(done)
        a.scatter(trial[done], v[done], s=18, color="tab:blue", label="complete trial", zorder=3)
        if (pruned & np.isfinite(v)).any():
            m = pruned & np.isfinite(v)
            a.scatter(
                trial[m],
                v[m],
                marker="x",
                s=30,
                color="tab:gray",
                label="pruned (last reported value)",
                zorder=3,
            )
        if done.any() and len(objs) == 1:
            vv = np.where(done, v, np.inf if d == "MINIMIZE" else -np.inf)
            best = np.minimum.accumulate(vv) if d == "MINIMIZE" else np.maximum.accumulate(vv)
            ok = np.isfinite(best)
            a.step(trial[ok], best[ok], where="post", color="tab:red", label="best so far")
        if "heldout_rmse" in ds and name == "objective_rmse" and "default" in ds["setting"]:
            ref = float(ds["heldout_rmse"].sel(setting="default", split="train"))
            a.axhline(ref, color="k", ls="--", lw=0.8, label=f"default settings ({ref:.4f})")
        long = str(ds[name].attrs.get("long_name", name))
        a.set(ylabel=f"{name.removeprefix('objective_')} (normalized, -)")
        a.set_title(long, fontsize=9)
        a.grid(alpha=0.3)
        a.legend(fontsize=8, loc="upper right")
    ax[-1, 0].set_xlabel("trial number")
    n_done = int((state == "COMPLETE").sum()) if state is not None else len(trial)
    n_pr = int((state == "PRUNED").sum()) if state is not None else 0
    cap = (
        f"Optuna study `{ds.attrs.get('study_name', '')}`: objective (mean overall RMSE of the "
        f"training samples, 8 displacement channels, normalized) per trial, {n_done} complete and "
        f"{n_pr} pruned of {len(trial)} trials; dashed: the default settings on the same samples."
    )
    return save(fig, out_dir, "study_history", cap)


def _log_ticks(x: np.ndarray):
    """At least three readable ticks on a log axis over the values (None: no finite values).

    Matplotlib's LogLocator leaves a single tick on a span of less than a decade (a study's
    0.6-1.8 range of ``r0_scale``); 1-2-5 steps are used, then finer ones.
    """
    from matplotlib.ticker import FixedLocator

    x = x[np.isfinite(x) & (x > 0)]
    if not x.size:
        return None
    lo, hi = float(x.min()), float(x.max())  # ticks inside the data: always in view
    for mant in ((1, 2, 5), (1, 2, 3, 5), (1, 1.5, 2, 3, 5, 7), tuple(range(1, 10))):
        ticks = [m * 10.0**e for e in range(-6, 7) for m in mant]
        inside = [t for t in ticks if lo <= t <= hi]
        if len(inside) > 8:  # several decades: the default locator reads well
            return None
        if len(inside) >= 3:
            return FixedLocator(inside)
    return FixedLocator(inside) if inside else None


@figure("study_params")
def study_params(inputs: Inputs, out_dir: Path) -> Figure:
    """Small multiples of the objective against each tuned parameter."""
    ds = _study(inputs)
    obj = next(str(v) for v in ds.data_vars if str(v).startswith("objective_"))
    params = [str(v) for v in ds.data_vars if str(v).startswith("param_")]
    if not params:
        raise Skip(f"the study export holds no param_* variables: {RUN_STUDY}.")
    try:
        space = {s["name"]: s for s in json.loads(str(ds.attrs.get("search_space", "[]")))}
    except (json.JSONDecodeError, TypeError, KeyError):
        space = {}
    state = np.asarray(ds["state"].values).astype(str) if "state" in ds else None
    y = ds[obj].values.astype(float)
    done = (state == "COMPLETE") if state is not None else np.isfinite(y)
    best = int(np.nanargmin(np.where(done, y, np.nan))) if done.any() else None
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    rng = np.random.default_rng(0)
    ncols = 3
    nrows = -(-len(params) // ncols)
    fig, ax = new_figure(nrows, ncols, (11, 2.9 * nrows + 0.3), sharey=True)
    for k, p in enumerate(params):
        a = ax[k // ncols, k % ncols]
        name = p.removeprefix("param_")
        x = ds[p].values
        spec = space.get(name, {})
        categorical = x.dtype.kind in "OUS" or spec.get("type") == "categorical"
        if categorical:
            cats = [_cat(c) for c in (spec.get("choices") or sorted({_cat(v) for v in x}))]
            xs = np.array([cats.index(_cat(v)) if _cat(v) in cats else np.nan for v in x], float)
            xs = xs + rng.uniform(-0.12, 0.12, xs.size)
            a.set_xticks(range(len(cats)), cats)
            a.set_xlim(-0.5, len(cats) - 0.5)
        else:
            xs = x.astype(float)
            if spec.get("log"):
                a.set_xscale("log")
                a.xaxis.set_major_locator(_log_ticks(xs) or LogLocator(subs=(1.0, 2.0, 5.0)))
                a.xaxis.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
                a.xaxis.set_minor_formatter(NullFormatter())
        m = done & np.isfinite(xs)
        a.scatter(xs[m], y[m], s=14, color="tab:blue", alpha=0.7, label="complete trial")
        if best is not None and np.isfinite(xs[best]):
            a.scatter(
                xs[best], y[best], marker="*", s=140, color="tab:red", zorder=4, label="best trial"
            )
        if "default" in spec and spec["default"] is not None:
            dv = spec["default"]
            if categorical:
                dv = cats.index(_cat(dv)) if _cat(dv) in cats else None
            if dv is not None:
                a.axvline(float(dv), color="k", ls=":", lw=0.8, label="default")
        a.set_xlabel(str(spec.get("key", name)))
        a.grid(alpha=0.3)
        if k % ncols == 0:
            a.set_ylabel(f"{obj.removeprefix('objective_')} (-)")
    for k in range(len(params), nrows * ncols):
        ax[k // ncols, k % ncols].set_visible(False)
    ax[0, 0].legend(fontsize=7, loc="upper right")
    cap = (
        f"Optuna study `{ds.attrs.get('study_name', '')}`: objective (training RMSE, normalized) "
        f"of the complete trials against each tuned parameter (star: best trial, dotted: the "
        f"default); trials where a parameter is inactive (e.g. threshold_k with refresh every) "
        "are absent from its panel."
    )
    return save(fig, out_dir, "study_params", cap)


def _cat(v: object) -> str:
    """A categorical value as text (``3``, ``3.0`` and ``"3"`` alike)."""
    try:
        return f"{float(v):g}"
    except (TypeError, ValueError):
        return str(v)


def study_plots(inputs: Inputs, out_dir: Path) -> list[Figure]:
    """Copies of the study's own Optuna PNGs (``<trials.nc dir>/plots/*.png``).

    Parameters
    ----------
    inputs : Inputs
        The report inputs (the study and its path are used).
    out_dir : Path
        Where the copies go (``study_optuna_<stem>.png``).

    Returns
    -------
    list of Figure
        Empty when there is no study or no plots folder.
    """
    if inputs.study is None or "study" not in inputs.paths:
        return []
    folder = Path(inputs.paths["study"]).parent / "plots"
    out = []
    name = inputs.study.attrs.get("study_name", "")
    for png in sorted(folder.glob("*.png")) if folder.is_dir() else []:
        if png.stem in LEFT_OUT:  # unreadable at report size; our own figures show it better
            continue
        fname = f"study_optuna_{png.stem}"
        dest = Path(out_dir) / f"{fname}.png"
        shutil.copyfile(png, dest)
        what = _OPTUNA.get(png.stem, f"`{png.stem}` plot")
        cap = f"Optuna's own matplotlib visualisation of study `{name}`: {what}."
        out.append(Figure(name=fname, caption=cap, path=dest))
    return out
