"""Exporting a study: ``trials.nc``, the tuned configs, the figures, the printed summary.

Export (``experiments/studies/<name>/``): ``trials.nc`` (trial x parameters, metrics, states,
intermediate values, per-sample RMSE, positions, seeds, the abandoned reasons, and the
held-out table), ``best_overrides.txt`` (a command line), ``summary.json`` (with
``defaults_beaten`` and ``verdict``, written by :func:`~workbench.tune.study.run_study`), the
tuned configs ``experiments/studies/conf/filter/tuned_<name>.yaml`` and
``.../model/tuned_<name>.yaml`` (``python -m workbench filter=tuned_<name> model=tuned_<name>``
picks them up through the search path of ``conf/config.yaml``), and PNG figures (optimisation
history, parameter importances, parallel coordinates, contour, intermediate values; the Pareto
front for two objectives).

The tuned configs and ``best_overrides.txt`` are written only when the best trial beats the
defaults on the training objective: otherwise the summary says so and those an earlier run of
the same study name wrote are removed (they would present settings this study does not
support; only files carrying the header of :func:`write_tuned` go). Every file is written
atomically (``workbench.fsio``); ``trials.nc`` is never read back, only rewritten.
"""

from __future__ import annotations

import json
import logging
import shlex
import warnings
from collections.abc import Sequence
from pathlib import Path

import numpy as np
import optuna
from omegaconf import OmegaConf

from workbench.fsio import atomic_write, ensure_dir, guarded, write_netcdf_atomic, write_text_atomic
from workbench.tune.resume import is_abandoned
from workbench.tune.space import overrides_string, with_values

log = logging.getLogger("workbench")


def export(study, params, summary, folder: Path, conf_out: Path, base, names, plots: bool):
    """Write trials.nc, the figures and, if the defaults are beaten, the tuned settings.

    The tuned configs and ``best_overrides.txt`` are written only when the best trial beats the
    defaults on the training objective; otherwise the ones a previous run of this study name
    wrote are removed (they would present settings this study does not support).

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space.
    summary : dict
        :func:`~workbench.tune.study.held_out` result.
    folder : Path
        The study folder.
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<study>.yaml``).
    base : DictConfig
        The experiment config the trials started from.
    names : tuple of str
        Objective names.
    plots : bool
        Also save the figures.

    Returns
    -------
    dict
        Name to path of every file written.
    """
    paths = {"trials": folder / "trials.nc"}
    write_netcdf_atomic(trials_dataset(study, params, summary, base, names), paths["trials"])
    if summary.get("defaults_beaten"):
        paths.update(write_tuned(study.study_name, summary, folder, conf_out, base))
    else:
        summary["removed"] = [
            str(p) for p in remove_stale_tuned(study.study_name, folder, conf_out)
        ]
    if plots:
        paths.update(save_plots(study, folder / "plots", names))
    return paths


def trials_dataset(study, params, summary, base, names):
    """The study as an :class:`xarray.Dataset` (trial x parameters, metrics, held-out table).

    Parameters
    ----------
    study : optuna.Study
        The study.
    params : list of Param
        The search space (one ``param_<name>`` variable each).
    summary : dict
        :func:`~workbench.tune.study.held_out` result (training and test samples, the
        held-out table).
    base : DictConfig
        The experiment config the trials started from (stored as ``config_yaml``).
    names : tuple of str
        Objective names (one ``objective_<name>`` variable each).

    Returns
    -------
    xarray.Dataset
        Dimension ``trial`` (and ``train_sample``, ``samples_done``; ``setting``, ``split``
        and ``test_sample`` with a held-out table), CF attributes on every variable.
    """
    import xarray as xr

    trials = study.get_trials(deepcopy=False)
    steps = sorted({k for t in trials for k in t.intermediate_values})
    dv = {
        **_trial_vars(trials),
        **_value_vars(trials, params, names),
        **_sample_vars(trials, summary["train"], steps),
    }
    coords = {
        "trial": ("trial", np.array([t.number for t in trials])),
        "train_sample": ("train_sample", summary["train"]),
        "samples_done": ("samples_done", np.array(steps, int)),
    }
    if len(names) > 1 and summary.get("n_complete"):
        front = {t.number for t in study.best_trials}
        dv["pareto"] = (
            "trial",
            np.array([t.number in front for t in trials]),
            {"long_name": "on the Pareto front"},
        )
    if "heldout" in summary:
        hv, hc = _heldout_vars(summary)
        dv.update(hv)
        coords.update(hc)
    ds = xr.Dataset(dv, coords=coords)
    ds.attrs.update(_study_attrs(study, params, summary, base, names))
    return ds


def _trial_vars(trials) -> dict:
    """The per-trial variables of ``trials.nc``: state, worker, seed, settings, outcome, times."""
    return {
        "state": (
            "trial",
            np.array([t.state.name for t in trials]),
            {"long_name": "Optuna trial state"},
        ),
        "worker": (
            "trial",
            np.array([t.user_attrs.get("worker", -1) for t in trials]),
            {"long_name": "worker index"},
        ),
        "sampler_seed": (
            "trial",
            np.array([t.user_attrs.get("sampler_seed", -1) for t in trials]),
            {"long_name": "sampler seed of the trial (study seed, worker, ordinal)"},
        ),
        "overrides": (
            "trial",
            np.array([t.user_attrs.get("overrides", "") for t in trials]),
            {"long_name": "the trial's settings as Hydra overrides"},
        ),
        "error": (
            "trial",
            np.array([t.user_attrs.get("error", "") for t in trials]),
            {"long_name": "why the objective failed the trial"},
        ),
        "abandoned": (
            "trial",
            np.array([_abandoned_reason(t) for t in trials]),
            {"long_name": "why the trial was abandoned (it does not count; its position re-ran)"},
        ),
        "ordinal": (
            "trial",
            np.array([t.user_attrs.get("ordinal", -1) for t in trials]),
            {"long_name": "position among the trials that count (seeds the sampler)"},
        ),
        "defaults": (
            "trial",
            np.array([bool(t.user_attrs.get("defaults")) for t in trials]),
            {"long_name": "the trial of the default (paper) settings"},
        ),
        "wall_s": (
            "trial",
            np.array([t.user_attrs.get("wall_s", np.nan) for t in trials], float),
            {"units": "s", "long_name": "evaluation time"},
        ),
        "refreshes": (
            "trial",
            np.array([t.user_attrs.get("refreshes", np.nan) for t in trials], float),
            {"units": "1", "long_name": "model refreshes per sample (segment)"},
        ),
        "datetime_start": ("trial", np.array([str(t.datetime_start or "") for t in trials])),
        "datetime_complete": ("trial", np.array([str(t.datetime_complete or "") for t in trials])),
    }


def _value_vars(trials, params, names) -> dict:
    """The objective values and the parameters of every trial (NaN or "" where not sampled)."""
    dv = {}
    for j, name in enumerate(names):
        vals = [t.values[j] if t.values is not None else np.nan for t in trials]
        dv[f"objective_{name}"] = (
            "trial",
            np.array(vals, float),
            {"long_name": f"objective {j}: {name} (training samples)"},
        )
    for p in params:
        raw = [t.params.get(p.name) for t in trials]
        if p.type != "categorical" or all(isinstance(v, int | float) or v is None for v in raw):
            arr = np.array([np.nan if v is None else float(v) for v in raw])
        else:
            arr = np.array(["" if v is None else str(v) for v in raw])
        dv[f"param_{p.name}"] = (
            "trial",
            arr,
            {"long_name": f"{p.key} ({p.type})", "config_key": p.key},
        )
    return dv


def _sample_vars(trials, train: list, steps: list) -> dict:
    """Per-sample training RMSE and the intermediate values (running mean) of every trial."""
    per = np.full((len(trials), len(train)), np.nan)
    for i, t in enumerate(trials):
        for j, s_ in enumerate(train):
            per[i, j] = t.user_attrs.get("per_sample", {}).get(s_, np.nan)
    inter = np.full((len(trials), len(steps)), np.nan)
    for i, t in enumerate(trials):
        for j, k in enumerate(steps):
            inter[i, j] = t.intermediate_values.get(k, np.nan)
    return {
        "rmse_train_sample": (
            ("trial", "train_sample"),
            per,
            {"units": "1", "long_name": "overall RMSE per training sample"},
        ),
        "intermediate": (
            ("trial", "samples_done"),
            inter,
            {"units": "1", "long_name": "running mean RMSE after n samples"},
        ),
    }


def _heldout_vars(summary: dict) -> tuple[dict, dict]:
    """The held-out table (default and tuned settings, train and test) and its coordinates."""
    table, test = summary["heldout_per_sample"], summary["test"]
    coords = {
        "setting": ("setting", ["default", "tuned"]),
        "test_sample": ("test_sample", test),
        "split": ("split", ["train", "test"]),
    }
    dv = {
        "heldout_rmse": (
            ("setting", "split"),
            np.array(
                [
                    [summary["heldout"][s][sp] for sp in ("train", "test")]
                    for s in ("default", "tuned")
                ]
            ),
            {"units": "1", "long_name": "mean overall RMSE (8 displacement channels)"},
        ),
        "heldout_rmse_test_sample": (
            ("setting", "test_sample"),
            np.array(
                [[table[s]["test"].get(x, np.nan) for x in test] for s in ("default", "tuned")]
            ),
            {"units": "1", "long_name": "overall RMSE per held-out sample"},
        ),
    }
    return dv, coords


def _study_attrs(study, params, summary: dict, base, names) -> dict:
    """The global attributes of ``trials.nc``: the study, its space, summary, provenance."""
    from workbench.results import git_state, now_iso

    g = git_state()
    return {
        "title": f"Optuna study {study.study_name}",
        "Conventions": "CF-1.10",
        "study_name": study.study_name,
        "directions": json.dumps([d.name for d in study.directions]),
        "objectives": json.dumps(list(names)),
        "search_space": json.dumps([p.__dict__ for p in params], default=str),
        "summary": json.dumps(
            {k: v for k, v in summary.items() if k != "heldout_per_sample"}, default=str
        ),
        "exported_at": now_iso(),
        "git_commit": str(g["git_commit"]),
        "git_dirty": str(g["git_dirty"]),
        "config_yaml": OmegaConf.to_yaml(base),
    }


def _abandoned_reason(trial) -> str:
    if not is_abandoned(trial):
        return ""
    return str(trial.user_attrs.get("abandoned", "stopped from outside the objective"))


def _tuned_header(name: str) -> str:
    return f"# Tuned by `python -m workbench.tune` (study {name}, trial "


#: The config groups a study exports as ``<group>/tuned_<study>.yaml``.
TUNED_GROUPS = ("filter", "model")


def tuned_command(label: str, best: dict[str, object], given: Sequence[str] = ()) -> str:
    """The overrides that run the best trial as the study ran it.

    Parameters
    ----------
    label : str
        The tuned configs' option name (``tuned_<study>``).
    best : dict
        The best trial's settings, config path to value.
    given : sequence of str
        The study's command-line overrides (``data=openfast``, ``data.dir=...``,
        ``protocol=truth``, ...).

    Returns
    -------
    str
        ``filter=<label> model=<label>``, then the given overrides of the other groups (those
        of filter, model, study and worker left out: the tuned configs hold the first two), then
        the searched keys of other groups (e.g. ``protocol.identify_on=truth``), which the tuned
        configs cannot carry; shell-quoted where needed.
    """
    rest = {k: v for k, v in best.items() if k.split(".", 1)[0] not in TUNED_GROUPS}
    skip = (*TUNED_GROUPS, "study", "worker", "hydra")
    kept = [o for o in given if _override_key(o).replace("/", ".").split(".")[0] not in skip]
    kept = [shlex.quote(o) for o in kept if _override_key(o) not in rest]
    groups = [f"{g}={label}" for g in TUNED_GROUPS]
    return " ".join([*groups, *kept, *([overrides_string(rest)] if rest else [])])


def _override_key(override: str) -> str:
    """The key of a Hydra override (``+a.b=1``, ``~a.b``, ``a=x`` -> ``a.b``, ``a.b``, ``a``)."""
    return override.lstrip("+~").split("=", 1)[0]


def write_tuned(name: str, summary: dict, folder: Path, conf_out: Path, base) -> dict:
    """Write the tuned filter and model configs and ``best_overrides.txt`` (atomically).

    Parameters
    ----------
    name : str
        The study name (the configs are ``tuned_<name>.yaml``).
    summary : dict
        :func:`~workbench.tune.study.held_out` result with the defaults beaten (``best_settings``,
        ``best_overrides``, ``best_trial``, ``heldout``).
    folder : Path
        The study folder (``best_overrides.txt``).
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<name>.yaml``).
    base : DictConfig
        The experiment config the trials started from.

    Returns
    -------
    dict
        ``tuned_filter``, ``tuned_model`` and ``overrides`` to the path written.
    """
    from workbench.results import now_iso

    paths = {}
    tuned = with_values(base, summary["best_settings"])
    label = f"tuned_{name}"
    OmegaConf.update(tuned, "model.name", label, merge=False)
    # the study's history (long windows, threshold calibration) travels with the model
    hist = max(float(tuned.case.history_s), float(tuned.model.get("min_history_s", 0)))
    OmegaConf.update(tuned, "model.min_history_s", hist, merge=False)
    summary["tuned_command"] = use = tuned_command(
        label, summary["best_settings"], summary.get("given_overrides", ())
    )
    for group in TUNED_GROUPS:
        path = conf_out / group / f"{label}.yaml"
        text = (
            f"{_tuned_header(name)}{summary['best_trial']}, {now_iso()}); use {use}.\n"
            f"# Held-out RMSE: tuned {summary['heldout']['tuned']['test']:.4f}, "
            f"default {summary['heldout']['default']['test']:.4f}.\n"
            + OmegaConf.to_yaml(tuned[group])
        )
        write_text_atomic(path, text)
        paths[f"tuned_{group}"] = path
    paths["overrides"] = folder / "best_overrides.txt"
    write_text_atomic(paths["overrides"], summary["best_overrides"] + "\n")
    return paths


def remove_stale_tuned(name: str, folder: Path, conf_out: Path) -> list[Path]:
    """Remove the tuned configs and ``best_overrides.txt`` an earlier run of ``name`` wrote.

    Only files this module wrote are removed: a tuned config must start with its header.

    Parameters
    ----------
    name : str
        The study name.
    folder : Path
        The study folder (``best_overrides.txt``).
    conf_out : Path
        Folder of the tuned configs (``<group>/tuned_<name>.yaml``).

    Returns
    -------
    list of Path
        The files removed.
    """
    out = []
    for path in [conf_out / g / f"tuned_{name}.yaml" for g in TUNED_GROUPS]:
        with guarded("read", path):
            ours = path.is_file() and path.read_text().startswith(_tuned_header(name))
        if ours:
            out.append(path)
    if (folder / "best_overrides.txt").is_file():
        out.append(folder / "best_overrides.txt")
    for path in out:
        with guarded("remove", path):
            path.unlink()
        log.warning(f"removed {path}: the defaults are not beaten, the file was stale")
    return out


def save_plots(study, folder: Path, names) -> dict[str, Path]:
    """Optuna's matplotlib figures of the study as PNG (those the trials allow).

    Parameters
    ----------
    study : optuna.Study
        The study.
    folder : Path
        Where the PNGs go.
    names : tuple of str
        Objective names.

    Returns
    -------
    dict
        ``plot_<name>`` to path.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import optuna.visualization.matplotlib as vm
    from optuna.trial import TrialState

    complete = study.get_trials(deepcopy=False, states=(TrialState.COMPLETE,))
    out: dict[str, Path] = {}
    if len(complete) < 2:
        return out
    ensure_dir(folder)
    multi = len(names) > 1
    target = (lambda t: t.values[0]) if multi else None
    plots = {
        "history": lambda: vm.plot_optimization_history(study, target=target, target_name=names[0]),
        "importances": lambda: vm.plot_param_importances(
            study, target=target, target_name=names[0]
        ),
        "parallel": lambda: vm.plot_parallel_coordinate(  # the 5 most important: readable
            study,
            params=_top_params(study, 5, numeric_only=False),
            target=target,
            target_name=names[0],
        ),
        "contour": lambda: vm.plot_contour(
            study, params=_top_params(study, 2), target=target, target_name=names[0]
        ),
    }
    if not multi:
        plots["intermediate"] = lambda: vm.plot_intermediate_values(study)
    else:
        plots["pareto"] = lambda: vm.plot_pareto_front(study, target_names=list(names))
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        for name, make in plots.items():
            try:
                ax = make()
            except (ValueError, RuntimeError, ZeroDivisionError) as exc:
                log.warning(f"plot {name} skipped: {exc}")
                continue
            fig = ax.figure if hasattr(ax, "figure") else np.asarray(ax).ravel()[0].figure
            if name == "intermediate" and len(study.trials) > 12 and ax.get_legend():
                ax.get_legend().remove()  # one entry per trial: unreadable beyond a dozen
                ax.set_title(f"Intermediate values of {len(study.trials)} trials (pruning)")
                ax.set_xlabel("training samples evaluated")
                ax.set_ylabel("mean overall RMSE so far (normalized)")
            fig.set_size_inches(9, 6) if name != "contour" else fig.set_size_inches(8, 7)
            fig.tight_layout()
            path = folder / f"{name}.png"
            try:
                atomic_write(path, lambda tmp, fig=fig: fig.savefig(tmp, dpi=110, format="png"))
            finally:
                plt.close(fig)
            out[f"plot_{name}"] = path
    return out


def _top_params(study, k: int, numeric_only: bool = True) -> list[str]:
    """The ``k`` most important (numeric) parameters (fANOVA; contour and parallel plots)."""
    numeric = {
        name
        for t in study.trials
        for name, v in t.params.items()
        if isinstance(v, int | float) and not isinstance(v, bool)
    }
    try:
        target = (lambda t: t.values[0]) if len(study.directions) > 1 else None
        ranked = list(optuna.importance.get_param_importances(study, target=target))
    except (ValueError, RuntimeError):
        ranked = sorted(numeric)
    if not numeric_only:
        return ranked[:k]
    return [n for n in ranked if n in numeric][:k]


def print_summary(summary: dict) -> None:
    """The held-out table and the best settings."""
    from rich.table import Table

    from workbench.cli import console

    con = console()
    if "heldout" not in summary:
        con.print(f"study {summary['study']}: no completed trial.")
        return
    gone = summary.get("n_abandoned", 0)
    tab = Table(
        title=f"study {summary['study']}: mean overall RMSE (8 displacement channels), "
        f"{summary['n_complete']} of {summary['n_trials'] - gone} trials complete"
        + (f" ({gone} abandoned and run again)" if gone else "")
    )
    for c in (
        "settings",
        f"train ({len(summary['train'])} samples)",
        f"held-out ({len(summary['test'])} samples)",
    ):
        tab.add_column(c, justify="left" if c == "settings" else "right")
    for s in ("default", "tuned"):
        h = summary["heldout"][s]
        label = "defaults (paper)" if s == "default" else f"best trial {summary['best_trial']}"
        if s == "tuned" and summary.get("best_trial") == summary.get("defaults_trial"):
            label += " (the defaults)"
        tab.add_row(label, f"{h['train']:.4f}", f"{h['test']:.4f}")
    con.print(tab)
    if summary.get("defaults_beaten"):
        con.print(f"best settings: {summary['best_overrides']}")
        if "tuned_command" in summary:
            con.print(f"run them: python -m workbench {summary['tuned_command']}")
    else:
        con.print(f"[bold]{summary['verdict']}[/bold]")
    for k, v in summary.get("paths", {}).items():
        con.print(f"  {k}: {v}")
