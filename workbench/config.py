"""From Hydra configs to the workbench's plain objects (the edge layer).

Shared by the entry points (``python -m workbench``, ``python -m workbench.tune``,
``python -m workbench.runs``): every setting is converted and validated here, with one clear
sentence per bad value, so the numerical layers only see dataclasses and plain values.
"""

from __future__ import annotations

import os
import secrets
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, ListConfig, OmegaConf

from workbench.errors import ConfigError
from workbench.fsio import path_component, safe_name

#: Top-level keys that do not change a job's result (excluded from its hash).
OUTPUT_KEYS = ("save", "resume", "sweep_name", "hydra")
#: Series kept by ``series: auto`` in jobs of more than four samples (Table 4's S6, the
#: time-series figures' S1 and S5).
SHOWCASE = ("S1", "S5", "S6")


def _register_resolvers() -> None:
    """Resolvers of conf/config.yaml that keep output folders inside the experiments folder.

    ``${wb_name:${sweep_name},sweep_name}`` refuses a setting that names a folder but is not a
    plain name (one sentence naming the setting: ``sweep_name``, ``study.name``, ``worker``);
    ``${wb_path:${hydra.job.override_dirname}}`` makes a job folder's name safe (an override
    value such as ``model.name=../../x`` cannot climb out of the sweep folder). Registered on
    import, so launcher workers (joblib, submitit) that unpickle the entry point have them too.
    """
    if not OmegaConf.has_resolver("wb_name"):
        OmegaConf.register_new_resolver("wb_name", lambda v, what: safe_name(v, what))
    if not OmegaConf.has_resolver("wb_path"):
        OmegaConf.register_new_resolver("wb_path", path_component)


_register_resolvers()


def conf_dir() -> str:
    """Absolute path of the packaged ``conf/`` (wheel) or the repository's ``conf/`` (editable)."""
    here = Path(__file__).resolve().parent
    for cand in (here / "conf", here.parent / "conf"):
        if (cand / "config.yaml").exists():
            return str(cand)
    raise RuntimeError("workbench configuration folder 'conf' not found next to the package")


def num(cfg: DictConfig, path: str, kind: type, *, optional: bool = False):
    """The setting at ``path`` as ``kind`` (int, float or bool), or one clear ConfigError.

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    path : str
        Dotted key (``model.rank``).
    kind : {int, float, bool}
        Wanted type (an integer-valued float is accepted as int; bools are never numbers).
    optional : bool
        Return None for a missing or null setting instead of failing.

    Returns
    -------
    int, float, bool or None
    """
    node: object = cfg
    for part in path.split("."):
        node = node.get(part) if isinstance(node, DictConfig) else None
    if node is None and optional:
        return None
    try:
        if kind is bool:
            if isinstance(node, bool):
                return node
            raise TypeError
        if kind is int:
            if isinstance(node, bool) or (isinstance(node, float) and not node.is_integer()):
                raise TypeError
            return int(node)  # type: ignore[arg-type]
        if isinstance(node, bool):
            raise TypeError
        return float(node)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        what = {int: "an integer", float: "a number", bool: "true or false"}[kind]
        raise ConfigError(f"{path} must be {what}, got {node!r}.") from None


def source_from_cfg(cfg: DictConfig):
    """Build the data source of a ``data`` config group entry."""
    from workbench.data import BuiltinSource, OpenFASTSource

    kind = cfg.get("source")
    if kind == "builtin":
        return BuiltinSource(current=cfg.get("current"), use_cache=bool(cfg.get("use_cache", True)))
    if kind == "openfast":
        if cfg.get("dir") in (None, "???") or OmegaConf.is_missing(cfg, "dir"):
            raise ConfigError("data=openfast needs data.dir=<folder with DLC1.outb, ...>.")
        cm = cfg.get("channel_map")
        cmap = OmegaConf.to_container(cm, resolve=True) if isinstance(cm, DictConfig) else cm
        activate_catalogue(cfg)
        return OpenFASTSource(
            cfg.dir, pattern=cfg.get("pattern", "{dlc}.outb"), channel_map=cmap or None
        )
    raise ConfigError(f"unknown data source {kind!r}; expected 'builtin' or 'openfast'.")


def activate_catalogue(data: DictConfig) -> None:
    """Make the samples of ``data`` the active catalogue (:mod:`workbench.data.catalogue`).

    The paper's matrix unless ``data=openfast`` points at a folder of your own runs.
    """
    from pathlib import Path

    from workbench.data import catalogue as cat
    from workbench.data.cases import activate

    if data.get("source") != "openfast" or OmegaConf.is_missing(data, "dir"):
        activate(None)
        return
    folder = Path(str(data.dir)).expanduser()
    if not folder.is_dir() or (data.get("cases") in (None, "") and cat.is_paper_folder(folder)):
        activate(None)  # DLC1..DLC8: the paper's matrix (a missing folder fails at its read)
        return
    warm = data.get("warmup_s")
    activate(
        cat.folder_catalogue(
            str(data.dir),
            data.get("cases"),
            warmup_s=cat.WARMUP_S if warm is None else float(warm),
            segment_s=float(data.get("segment_s") or cat.SEGMENT_S),
        )
    )


def sensors_from_cfg(cfg: DictConfig):
    """Build the sensor model of a ``sensors`` config group entry."""
    from workbench.data import SensorModel

    d = OmegaConf.to_container(cfg, resolve=True)
    try:
        return SensorModel(**d)  # type: ignore[arg-type]
    except TypeError as exc:
        raise ConfigError(f"bad sensors settings: {exc}.") from None


def samples_from_cfg(cfg: DictConfig) -> list[str]:
    """The sample ids of the ``case`` group (``samples``: an id, a DLC, ``all`` or a list)."""
    from workbench.data.cases import select_samples

    if "data" in cfg:
        activate_catalogue(cfg.data)
    sel = cfg.case.get("samples")
    if isinstance(sel, DictConfig) or sel is None:
        raise ConfigError("case.samples must be a sample id, a DLC name, 'all' or a list of them.")
    items = OmegaConf.to_container(sel) if not isinstance(sel, str | int) else sel
    return [s.sample for s in select_samples(items)]


def series_from_cfg(cfg: DictConfig, samples: list[str]) -> bool | tuple[str, ...]:
    """Which samples keep their time series (``series``: auto, all, none or a list).

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    samples : list of str
        The job's samples (``auto`` keeps all of up to four, else the showcase ones).

    Returns
    -------
    bool or tuple of str
        ``EstimationConfig.keep_series``.
    """
    sel = cfg.get("series", "auto")
    if sel in ("all", True):
        return True
    if sel in ("none", False, None):
        return False
    if sel == "auto":
        return True if len(samples) <= 4 else tuple(s for s in SHOWCASE if s in samples)
    if isinstance(sel, str):
        sel = [sel]
    from workbench.data.cases import select_samples

    return tuple(s.sample for s in select_samples(list(sel)))


def estimation_config_from_cfg(cfg: DictConfig, samples: list[str] | None = None):
    """The :class:`~workbench.estimate.EstimationConfig` of the model/filter/protocol groups.

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    samples : list of str, optional
        The job's samples (for the ``series`` policy; default: keep every series).

    Returns
    -------
    EstimationConfig
    """
    from workbench.estimate import EstimationConfig
    from workbench.filters.settings import preset
    from workbench.models.windowed import WindowConfig

    m, f = cfg.model, cfg.filter
    lags = m.get("input_lags", [0])
    window = WindowConfig(
        length=num(cfg, "model.window", int),
        step=num(cfg, "model.step", int),
        rank=num(cfg, "model.rank", int),
        method=str(m.method),
        ridge=num(cfg, "model.ridge", float),
        p=num(cfg, "model.p", int, optional=True),
        refresh=str(m.refresh),
        every_n=num(cfg, "model.every_n", int),
        iv_lags=int(m.get("iv_lags", 2)),
        tlsq_rank=num(cfg, "model.tlsq_rank", int, optional=True),
        kinematic=bool(m.get("kinematic", False)),
        stabilize=num(cfg, "model.stabilize", float, optional=True),
        input_lags=tuple(int(v) for v in (lags if lags is not None else [0])),
        control=bool(m.get("control", True)),
        delays=num(cfg, "model.delays", int, optional=True) or 1,
    )
    floats = (
        "rho",
        "beta",
        "lambda_max",
        "alpha",
        "eps",
        "threshold_k",
        "horizon_s",
        "average_s",
        "calibration_s",
    )
    scales = ("scale_alpha", "scale_min", "scale_max", "scale_prior")  # the adaptive filter
    shared = {k: num(cfg, f"filter.{k}", float) for k in floats}
    shared.update({k: num(cfg, f"filter.{k}", float) for k in scales if k in f})
    if "scale_r" in f:
        shared["scale_r"] = num(cfg, "filter.scale_r", bool)
    shared.update({k: f[k] for k in ("weight", "q_form")})
    shared.update({k: num(cfg, f"filter.{k}", bool) for k in ("adapt_r", "psd_estimators")})
    names = [str(v) for v in f.variants]
    if str(f.primary) not in names:  # the primary always runs
        names.append(str(f.primary))
    variants = tuple(preset(name, **shared) for name in names)
    return EstimationConfig(
        window=window,
        filters=variants,
        primary=str(f.primary),
        protocol=str(cfg.protocol.identify_on),
        smoother=bool(f.smoother),
        history_s=max(num(cfg, "case.history_s", float), float(m.get("min_history_s", 0.0))),
        segment_s=num(cfg, "case.segment_s", float),
        coordinates=str(f.get("coordinates", "full")),
        q0_scale=num(cfg, "filter.q0_scale", float, optional=True) or 1.0,
        r0_scale=num(cfg, "filter.r0_scale", float, optional=True) or 1.0,
        keep_series=series_from_cfg(cfg, samples) if samples is not None else True,
        offline_train_s=num(cfg, "protocol.train_s", float, optional=True) or 600.0,
        **_baseline(cfg),
        **_experiment(cfg),
    )


def _experiment(cfg: DictConfig) -> dict:
    """The ``experiment`` block: EstimationConfig fields under their own names (if given)."""
    e = cfg.get("experiment")
    if e is None:
        return {}
    out: dict = {}
    for key, kind in (
        ("q0_noise_correction", bool),
        ("forecast_stride_s", float),
        ("diagnostics", bool),
    ):
        if key in e:
            out[key] = num(cfg, f"experiment.{key}", kind)
    if "horizons_s" in e:
        h = e.horizons_s
        numbers = isinstance(h, ListConfig) and all(isinstance(v, int | float) for v in h)
        if not (numbers and len(h)):
            raise ConfigError(f"experiment.horizons_s must be a list of seconds, got {h!r}.")
        out["horizons_s"] = tuple(float(v) for v in h)
    return out


def _baseline(cfg: DictConfig) -> dict:
    """EstimationConfig.baseline from the ``baseline`` block."""
    from workbench.baselines.settings import BaselineSettings

    b = cfg.get("baseline")
    if b is None:
        return {}
    bools = ("physics", "oracle", "naive")
    return {
        "baseline": BaselineSettings(
            **{k: num(cfg, f"baseline.{k}", bool if k in bools else float) for k in b}
        )
    }


def science_of(cfg: DictConfig) -> dict:
    """The resolved config without the output-only keys (what a job's hash covers).

    The ``analysis`` settings belong to analysis jobs only: an estimation job's hash does not
    change with them.
    """
    d: dict = OmegaConf.to_container(cfg, resolve=True)  # type: ignore[assignment]
    skip = OUTPUT_KEYS if d.get("job") == "analysis" else (*OUTPUT_KEYS, "analysis")
    return {k: v for k, v in d.items() if k not in skip}


def one_sentence(exc: BaseException) -> str:
    """One sentence for a Hydra/OmegaConf composition or override error."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        group, _, name = str(exc.missing_cfg_file).rpartition("/")
        opts = list(exc.options or [])
        if group:
            from workbench.errors import close_matches

            return (
                f"unknown {group} option {name!r}{close_matches(name, opts)}; "
                f"expected one of {', '.join(opts)}."
                if opts
                else f"unknown config group {group!r} (in {exc.missing_cfg_file!r})."
            )
    from hydra.errors import ConfigCompositionException, OverrideParseException

    cause: BaseException | None = exc
    while cause is not None:  # a setting refused by a resolver (a path-safe name)
        if isinstance(cause, ConfigError):
            return str(cause)
        cause = cause.__cause__ or cause.__context__
    first = " ".join(str(exc).split("\n")[0].split())
    if isinstance(exc, OverrideParseException):
        return f"cannot parse the override {exc.override!r}: {first.rstrip('.')}."
    if isinstance(exc, ConfigCompositionException) and first.startswith("Could not override '"):
        key = first.split("'")[1]
        cause = str(exc.__cause__ or "")
        if "not in struct" in cause:
            return (
                f"unknown setting {key!r} (`python -m workbench --cfg job` lists the "
                f"settings; +{key}=... adds a new key)."
            )
    text = first
    cause = exc.__cause__
    if cause is not None and str(cause).strip():
        text = f"{text.rstrip('.')}: {str(cause).splitlines()[0].strip()}"
    return text if text.endswith(".") else text + "."


def run_hydra_app(app: Callable[[], object], failed: Callable[[], list] | None = None) -> int:
    """Run a ``@hydra.main`` app; composition errors become one sentence and exit code 2.

    Parameters
    ----------
    app : callable
        The decorated Hydra main function (called without arguments; it parses ``sys.argv``).
    failed : callable, optional
        Returns the kinds of the jobs that failed in a multirun ("user" or "bug"), for the
        exit code: 2 if all were bad input, 1 otherwise.

    Returns
    -------
    int
        The exit code. ``WORKBENCH_DEBUG=1`` re-raises composition errors with the traceback.
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    os.environ["WORKBENCH_LAUNCH_ID"] = secrets.token_hex(3)  # per launch; workers inherit it
    # the tuned-config search path (experiments/studies/conf) may not exist yet: not a problem
    quiet = "ignore:provider=hydra.searchpath in main:UserWarning"
    warnings.filterwarnings("ignore", message="provider=hydra.searchpath in main")
    old = os.environ.get("PYTHONWARNINGS", "")
    if quiet not in old:  # worker processes inherit it
        os.environ["PYTHONWARNINGS"] = f"{old},{quiet}" if old else quiet
    debug = bool(os.environ.get("WORKBENCH_DEBUG"))
    os.environ["HYDRA_FULL_ERROR"] = "1"  # let composition errors reach us (below)
    try:
        from workbench.cli import hold_blas_threads

        hold_blas_threads()
        app()
    except (HydraException, OmegaConfBaseException) as exc:
        if debug:
            raise
        print(f"error: {one_sentence(exc)}", file=sys.stderr)
        return 2
    except (Exception, KeyboardInterrupt) as exc:  # bad input, storage faults, Ctrl-C
        from workbench.cli import edge_failure

        failure = edge_failure(exc)
        if failure is None or debug:
            raise
        print(failure[1], file=sys.stderr)
        return failure[0]
    kinds = failed() if failed is not None else []
    if kinds:
        return 2 if set(kinds) == {"user"} else 1
    return 0
