"""What every figure shares: the figure protocol and registry, the canvas, captions, selectors.

A figure function has the signature of :class:`FigureFunction` and is registered with
:func:`figure` under the stem of its PNG; :mod:`workbench.report.figures` walks the registry in
the report's order. The helpers below draw on the Agg canvas (no pyplot state), name channels
and estimators for labels and captions, and pick the inputs a figure needs, raising
:class:`Skip` with one sentence naming what to run when they are absent.

Conventions: time series in physical units (the normalized estimates are converted back with the
job's ``scale_mean``/``scale_std``), heave/surge/pitch as the paper's three channels, 110 dpi.
"""

from __future__ import annotations

import inspect
from collections.abc import Callable
from pathlib import Path
from typing import Protocol

import numpy as np
import xarray as xr

from workbench.data.schema import units
from workbench.report.document import Figure
from workbench.report.inputs import PAPER_COMMAND, Inputs
from workbench.report.select import LABELS, analysis_settings, at, setting

DPI = 110
#: The paper's three channels of the time-series figures.
CHANNELS = ("PtfmHeave", "PtfmSurge", "PtfmPitch")
#: What to run for each missing input (the end of a skip sentence).
RUN_ANALYSIS = (
    f"run `{PAPER_COMMAND}` (or `python -m workbench +point=figures`) and pass its analysis.nc"
)
#: Line colour of each estimator (and of the truth and the measurement).
COLORS = {
    "truth": "black",
    "measure": "0.55",
    "dmd_prior": "tab:orange",
    "kf": "tab:blue",
    "stf": "tab:purple",
    "sage_husa": "tab:brown",
    "astkf": "tab:red",
    "adaptive": "darkgoldenrod",
    "rts": "tab:green",
    "physics_kf": "tab:cyan",
    "physics_oracle": "tab:gray",
    "kinematic_kf": "tab:olive",
    "random_walk_kf": "tab:pink",
    "lowpass": "0.3",
}
#: Dimensions of the data itself; any other dimension of the results is a swept setting.
DATA_DIMS = {"sample", "estimator", "variable", "group", "horizon", "step", "input"}

_SOURCES = {"openfast": "OpenFAST", "builtin": "built-in simulator"}


class Skip(Exception):
    """A figure whose input is absent; the message says what to run."""


# --------------------------------------------------------------------------- the figure protocol


class FigureFunction(Protocol):
    """A figure of the report: one function of ``(inputs, out_dir)`` per PNG.

    Each is registered with :func:`figure`, which appends the ``Parameters``/``Returns`` of
    :meth:`__call__` below to the function's own docstring (a line on what it draws, with the
    paper's figure number where there is one).
    """

    def __call__(self, inputs: Inputs, out_dir: Path) -> Figure:
        """Draw the figure from the stored inputs and write ``out_dir/<name>.png``.

        Parameters
        ----------
        inputs : Inputs
            The report inputs (results, analysis and study; each figure reads what it needs).
        out_dir : Path
            Where the PNG goes.

        Returns
        -------
        Figure
            Its name (the PNG's stem), caption and path.

        Raises
        ------
        Skip
            The input the figure needs is absent; the message says what to run for it.
        """
        ...


#: Every registered figure function by the name of its PNG, in the order of registration.
REGISTRY: dict[str, FigureFunction] = {}


def figure(name: str) -> Callable[[FigureFunction], FigureFunction]:
    """Decorator: register a figure function under ``name`` and complete its docstring.

    Parameters
    ----------
    name : str
        The figure's name, the stem of its PNG (``fig05_wind``); unique.

    Returns
    -------
    callable
        The decorator; it returns the function itself (its docstring extended by the
        ``Parameters``/``Returns`` of :class:`FigureFunction`).
    """

    def register(make: FigureFunction) -> FigureFunction:
        if name in REGISTRY:
            raise ValueError(f"two figures are named {name!r}")
        REGISTRY[name] = make
        if inspect.isfunction(make) and make.__doc__:
            protocol = inspect.getdoc(FigureFunction.__call__).split("\n\n", 1)[1]
            make.__doc__ = f"{inspect.cleandoc(make.__doc__)}\n\n{protocol}"
        return make

    return register


# --------------------------------------------------------------------------- canvas and labels


def new_figure(nrows: int = 1, ncols: int = 1, size: tuple[float, float] = (8.0, 4.5), **kw):
    """A matplotlib figure on the Agg canvas (no pyplot) and its axes.

    Parameters
    ----------
    nrows, ncols : int
        The grid of axes.
    size : (float, float)
        Width and height in inches.
    **kw
        Passed to ``Figure.subplots`` (``sharex``, ``width_ratios``, ...).

    Returns
    -------
    fig : matplotlib.figure.Figure
        The figure (constrained layout).
    axes : ndarray of Axes
        Always two-dimensional, ``(nrows, ncols)``.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=size, layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(nrows, ncols, squeeze=False, **kw)
    return fig, axes


def legend_top(fig, a, ncols: int | None = None) -> None:
    """One legend for the whole figure, above the panels (never over the data).

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    a : Axes
        The axes whose labelled lines the legend lists.
    ncols : int, optional
        Columns of the legend (default: one row).
    """
    h, lab = a.get_legend_handles_labels()
    fig.legend(h, lab, loc="outside upper center", ncols=ncols or len(h), fontsize=8, frameon=False)


def save(fig, out_dir: Path, name: str, caption: str) -> Figure:
    """Write ``fig`` to ``out_dir/<name>.png`` at :data:`DPI`.

    Parameters
    ----------
    fig : matplotlib.figure.Figure
        The figure.
    out_dir : Path
        The report's figure folder.
    name : str
        The figure's name, the PNG's stem.
    caption : str
        Its caption.

    Returns
    -------
    Figure
        The document's record of it.
    """
    path = Path(out_dir) / f"{name}.png"
    fig.savefig(path, dpi=DPI)
    return Figure(name=name, caption=caption, path=path)


def source_note(ds: xr.Dataset | None) -> str:
    """Caption sentence on the data source."""
    src = str(ds.attrs.get("source", "")) if ds is not None else ""
    if src == "builtin":
        return " Data: built-in simulator (an approximation of OpenFAST)."
    if src:
        return f" Data: {_SOURCES.get(src, src)} records."
    return ""


def nice(name: str) -> str:
    """Display name of a channel (``PtfmHeave`` -> ``heave``)."""
    rate = name.endswith("_dot")
    n = name[:-4] if rate else name
    n = {"TTDspFA": "tower-top fore-aft", "RotSpeed": "rotor speed"}.get(n, n)
    n = n[4:].lower() if n.startswith("Ptfm") else n
    return f"{n} rate" if rate else n


def channel_label(name: str) -> str:
    """Axis label of a channel with its unit (``PtfmHeave`` -> ``heave (m)``)."""
    return f"{nice(name)} ({units(name)})"


def estimator_label(est: str) -> str:
    """Display name of an estimator (:data:`workbench.report.select.LABELS`)."""
    return LABELS.get(est, est)


def span_text(samples: list[str]) -> str:
    """Samples for a caption: all of them, or the first and last of more than eight."""
    return ", ".join(samples) if len(samples) <= 8 else f"{samples[0]}...{samples[-1]}"


def boxes(a, groups: list[list[np.ndarray]], names: list[str], colors: list[str]) -> None:
    """Grouped box plots: ``groups[i][j]`` the values of series ``j`` at x position ``i``.

    Parameters
    ----------
    a : Axes
        Where to draw.
    groups : list of list of ndarray
        Per x position, the values of each series (individual values drawn as dots too).
    names : list of str
        Legend label of each series.
    colors : list of str
        Colour of each series.
    """
    from matplotlib.patches import Patch

    n = len(names)
    width = 0.75 / n
    rng = np.random.default_rng(0)
    for j in range(n):
        pos = np.arange(len(groups)) + (j - (n - 1) / 2) * width
        data = [g[j] for g in groups]
        a.boxplot(
            data,
            positions=pos,
            widths=width * 0.85,
            patch_artist=True,
            showfliers=False,
            boxprops={"facecolor": colors[j], "alpha": 0.35, "edgecolor": colors[j]},
            medianprops={"color": colors[j], "lw": 2},
            whiskerprops={"color": colors[j]},
            capprops={"color": colors[j]},
        )
        for p, d in zip(pos, data, strict=True):
            x = p + rng.uniform(-0.25, 0.25, len(d)) * width
            a.scatter(x, d, s=9, color=colors[j], alpha=0.45, lw=0, zorder=3)
    a.legend(
        handles=[
            Patch(facecolor=c, alpha=0.5, edgecolor=c, label=n)
            for n, c in zip(names, colors, strict=True)
        ],
        fontsize=8,
        loc="best",
    )


# --------------------------------------------------------------------------- the analysis


def need_analysis(inputs: Inputs, *names: str) -> xr.Dataset:
    """The paper analysis (analysis.nc) holding the variables ``names``; else :class:`Skip`."""
    ds = inputs.analysis
    if ds is None:
        raise Skip(f"needs the paper analyses: {RUN_ANALYSIS}.")
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise Skip(
            f"the analysis input lacks {missing[0]!r} (written by another version): "
            f"rerun `python -m workbench +point=figures`."
        )
    return ds


def window_text(ds: xr.Dataset, key: str) -> str:
    """An analysis window for a caption (``1685-1700 s``).

    Parameters
    ----------
    ds : xr.Dataset
        The analysis.
    key : str
        Its setting (``svd_window``, ``rom_window``, ...; :func:`analysis_settings`).

    Returns
    -------
    str
    """
    lo, hi = analysis_settings(ds)[key]
    return f"{lo:.0f}-{hi:.0f} s"


def dlc_of(ds: xr.Dataset, i: int) -> str:
    """The regular (0) or stochastic (1) DLC of the analysis.

    Parameters
    ----------
    ds : xr.Dataset
        The analysis.
    i : int
        0 for the regular, 1 for the stochastic DLC.

    Returns
    -------
    str
        Its name; :class:`Skip` if the analysis holds fewer DLCs.
    """
    dlcs = [str(d) for d in np.atleast_1d(ds["dlc"].values)]
    if i >= len(dlcs):
        raise Skip(f"the analysis holds only {dlcs}: {RUN_ANALYSIS}.")
    return dlcs[i]


def dt_of(ds: xr.Dataset) -> float:
    """The time step of a dataset in seconds (its ``dt`` attribute, 0.025 s if absent)."""
    return float(ds.attrs.get("dt", 0.025))


# --------------------------------------------------------------------------- the results


def need_results(inputs: Inputs) -> xr.Dataset:
    """The estimation results (results.nc); else :class:`Skip`."""
    if inputs.results is None:
        raise Skip(f"needs estimation results: run `{PAPER_COMMAND}` and pass its results.nc.")
    return inputs.results


def need_vars(ds: xr.Dataset, *names: str) -> None:
    """:class:`Skip` unless the results hold the variables ``names``."""
    missing = [n for n in names if n not in ds.variables]
    if missing:
        raise Skip(
            f"the results lack {missing[0]!r} (written by another version): "
            f"rerun `{PAPER_COMMAND}`."
        )


def describe(results: xr.Dataset, sel: dict) -> str:
    """The settings of a selector in words (for captions).

    Parameters
    ----------
    results : xr.Dataset
        The estimation results.
    sel : dict
        A selector (:mod:`workbench.report.select`); swept dimensions it leaves open are
        described at index 0.

    Returns
    -------
    str
    """
    full = dict(sel)
    for d in results.dims:  # swept dims the selector leaves open are taken at index 0
        if d not in DATA_DIMS and d not in full:
            full[d] = results[d].values[0] if d in results.coords else 0
    if not full and "point" in results.coords and results["point"].ndim == 0:
        full = {"point": str(results["point"].values)}
    head = ", ".join(f"{k} {v}" for k, v in full.items()) if full else "the stored setting"
    bits = []
    model, rank = setting(results, sel, "model"), setting(results, sel, "rank")
    if model:
        bits.append(f"{model.upper() if model != 'wdmd' else 'W-DMDc'} rank {rank}".strip())
    window = setting(results, sel, "window")
    if window:
        try:
            secs = f" ({int(window) * dt_of(results):g} s)"
        except ValueError:
            secs = ""
        bits.append(f"window {window} snapshots{secs}")
    refresh = setting(results, sel, "refresh")
    if refresh == "threshold":
        bits.append(f"threshold refresh k = {setting(results, sel, 'threshold_k')}")
    elif refresh:
        bits.append(f"refresh {refresh}")
    alpha = setting(results, sel, "alpha")
    if alpha:
        bits.append(f"alpha = {alpha}")
    protocol = setting(results, sel, "protocol")
    if protocol:
        bits.append(f"model identified on the {protocol}")
    return f"{head} ({', '.join(bits)})" if bits else head


def at_setting(results: xr.Dataset, sel: dict) -> xr.Dataset:
    """:func:`~workbench.report.select.at`, any dimension left beyond the data's at index 0.

    Parameters
    ----------
    results : xr.Dataset
        The estimation results.
    sel : dict
        A selector.

    Returns
    -------
    xr.Dataset
        The results at that setting, with only :data:`DATA_DIMS` left.
    """
    ds = at(results, sel)
    extra = [d for d in ds.dims if d not in DATA_DIMS]
    return ds.isel({d: 0 for d in extra}) if extra else ds


def sample_text(results: xr.Dataset, sample: str, t: np.ndarray | None = None) -> str:
    """A sample for a caption: its DLC, segment and time span (``sample S1 (DLC1, ...)``).

    Parameters
    ----------
    results : xr.Dataset
        The estimation results.
    sample : str
        The sample.
    t : ndarray, optional
        Its time axis (for the span).

    Returns
    -------
    str
    """
    bits = []
    for c in ("dlc", "segment"):
        if c in results.coords and "sample" in results[c].dims:
            v = results[c].sel(sample=sample).item()
            bits.append(f"segment {v}" if c == "segment" else str(v))
    if t is not None and np.isfinite(t).any():
        bits.append(f"{np.nanmin(t):.0f}-{np.nanmax(t):.0f} s")
    return f"sample {sample}" + (f" ({', '.join(bits)})" if bits else "")


def physical_series(
    results: xr.Dataset, sel: dict, sample: str, estimators: list[str], channels=CHANNELS
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The time series of one sample in physical units; :class:`Skip` if not kept.

    Parameters
    ----------
    results : xr.Dataset
        The estimation results.
    sel : dict
        The setting (selector).
    sample : str
        The sample.
    estimators : list of str
        The estimators wanted (``measure`` for the measurement).
    channels : sequence of str
        The channels (default :data:`CHANNELS`).

    Returns
    -------
    time : ndarray
        (step,) in seconds.
    truth : ndarray
        (step, channel).
    estimates : ndarray
        (estimator, step, channel).
    """
    need_vars(results, "truth", "estimate", "time", "scale_mean", "scale_std")
    ds = at_setting(results, sel)
    where = describe(results, sel)
    have = [str(s) for s in np.atleast_1d(ds["sample"].values)]
    if sample not in have:
        raise Skip(
            f"needs sample {sample} at {where} (the results hold {span_text(have)}): run "
            f"`{PAPER_COMMAND}`."
        )
    if "sample" in ds.dims:
        ds = ds.sel(sample=sample)
    have = [str(e) for e in ds["estimator"].values]
    missing = [e for e in estimators if e not in have]
    if missing:
        raise Skip(f"the results lack the estimator {missing[0]!r}: run `{PAPER_COMMAND}`.")
    ch = list(channels)
    mean = ds["scale_mean"].sel(variable=ch).values
    std = ds["scale_std"].sel(variable=ch).values
    truth = ds["truth"].sel(variable=ch).transpose("step", "variable").values
    if not np.isfinite(truth).any():
        raise Skip(
            f"the series of {sample} at {where} were not kept: rerun that job with "
            f"`series=all` (or `series=[{sample}]`)."
        )
    est = (
        ds["estimate"]
        .sel(estimator=estimators, variable=ch)
        .transpose("estimator", "step", "variable")
        .values
    )
    return ds["time"].values, truth * std + mean, est * std + mean
