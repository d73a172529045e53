"""The workbench's objects from a composed config: data source, samples, sensors, experiment.

Every dataclass is built by the generic :func:`~workbench.config.convert.from_node` from the
group whose keys are its fields (:mod:`workbench.config.schema` says which); the only readings
by hand are the ones that are no field: the data source (``data``), the sample selection
(``case.samples``), the series policy (``series``) and ``model.min_history_s``.
"""

from __future__ import annotations

import typing

from omegaconf import DictConfig, OmegaConf

from workbench.config.convert import (
    check_keys,
    convert,
    from_node,
    init_fields,
    node_values,
    value_at,
)
from workbench.config.schema import (
    ANALYSIS_KEYS,
    EDGE_KEYS,
    ESTIMATION_KEYS,
    GROUPS,
    PRESET_FIELDS,
    RUN_KEYS,
)
from workbench.errors import ConfigError

#: Series kept by ``series: auto`` in jobs of more than four samples (Table 4's S6, the
#: time-series figures' S1 and S5).
SHOWCASE = ("S1", "S5", "S6")


#: The keys of each data source's group (conf/data/<source>.yaml), all read here.
DATA_KEYS = {
    "builtin": ("source", "current", "use_cache"),
    "openfast": (
        "source",
        "dir",
        "pattern",
        "channel_map",
        "angular_rates",
        "cases",
        "warmup_s",
        "segment_s",
    ),
}


def check_run_keys(cfg: DictConfig) -> None:
    """Refuse a top-level key of an experiment config, or an ``analysis`` key, that no one reads.

    Raises
    ------
    ConfigError
        ``unknown setting <key> (did you mean ...?); the top level has ...`` (a mistyped
        ``+seriess=all``, say, would otherwise be composed and ignored).
    """
    check_keys(cfg, "", ("data", *GROUPS, *RUN_KEYS))
    if cfg.get("analysis") is not None:
        check_keys(cfg.analysis, "analysis", ANALYSIS_KEYS)


def source_from_cfg(cfg: DictConfig):
    """Build the data source of a ``data`` config group entry (an unknown key is refused)."""
    from workbench.data import BuiltinSource, OpenFASTSource

    kind = cfg.get("source")
    if kind in DATA_KEYS:
        check_keys(cfg, "data", DATA_KEYS[kind])
    if kind == "builtin":
        return BuiltinSource(
            current=convert(cfg.get("current"), float | None, "data.current"),
            use_cache=convert(cfg.get("use_cache", True), bool, "data.use_cache"),
        )
    if kind == "openfast":
        if cfg.get("dir") in (None, "???") or OmegaConf.is_missing(cfg, "dir"):
            raise ConfigError("data=openfast needs data.dir=<folder with DLC1.outb, ...>.")
        cm = cfg.get("channel_map")
        cmap = OmegaConf.to_container(cm, resolve=True) if isinstance(cm, DictConfig) else cm
        rates = cfg.get("angular_rates", "euler")
        if rates not in ("euler", "inertial"):
            raise ConfigError(f"data.angular_rates must be 'euler' or 'inertial', got {rates!r}.")
        activate_catalogue(cfg)
        return OpenFASTSource(
            cfg.dir,
            pattern=_pattern(cfg),
            channel_map=cmap or None,
            angular_rates=rates,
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
    if not folder.is_dir():
        activate(None)  # the paper's matrix: a missing folder fails at its read
        return
    warm, seg = data.get("warmup_s"), data.get("segment_s")
    activate(  # the paper's matrix for DLC1..DLC8 and no case file (folder_catalogue)
        cat.folder_catalogue(
            str(data.dir),
            data.get("cases"),
            warmup_s=cat.WARMUP_S if warm is None else convert(warm, float, "data.warmup_s"),
            segment_s=cat.SEGMENT_S if seg is None else convert(seg, float, "data.segment_s"),
            pattern=_pattern(data),
        )
    )


def _pattern(data: DictConfig) -> str:
    """``data.pattern``, its default where it is empty."""
    return str(data.get("pattern") or "{dlc}.outb")


def sensors_from_cfg(cfg: DictConfig):
    """The :class:`~workbench.data.SensorModel` of a ``sensors`` group (keys = its fields)."""
    from workbench.data import SensorModel

    return from_node(SensorModel, cfg, "sensors")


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
        The job's samples (``auto`` keeps all of up to four, else the showcase ones, or the
        first three where the job has none of them).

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
        if len(samples) <= 4:
            return True
        shown = tuple(s for s in SHOWCASE if s in samples)
        return shown or tuple(samples[: len(SHOWCASE)])  # e.g. your own runs: the first three
    if isinstance(sel, str):
        sel = [sel]
    from workbench.data.cases import select_samples

    return tuple(s.sample for s in select_samples(list(sel)))


def estimation_config_from_cfg(cfg: DictConfig, samples: list[str] | None = None):
    """The :class:`~workbench.estimate.EstimationConfig` of a composed config.

    Each field is read from its key (:data:`~workbench.config.schema.ESTIMATION_KEYS`) and
    converted by its annotation; ``model`` becomes the WindowConfig and ``baseline`` the
    BaselineSettings field by field, the filter variants are the presets of
    ``filter.variants`` (and ``filter.primary``) with the group's constants.

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    samples : list of str, optional
        The job's samples (for the ``series`` policy; default: keep every series).

    Returns
    -------
    EstimationConfig

    Raises
    ------
    ConfigError
        An unknown key in one of the groups, a value of the wrong kind, or a setting the
        dataclasses refuse (one sentence).
    """
    from workbench.estimate import EstimationConfig
    from workbench.models.windowed import WindowConfig

    hints, default = typing.get_type_hints(EstimationConfig), EstimationConfig()
    for group in ("protocol", "case", "experiment"):  # groups with no dataclass of their own
        if cfg.get(group) is not None:
            check_keys(cfg[group], group, [*EDGE_KEYS.get(group, ()), *_keys_in(group)])
    values: dict = {}
    for name, path in ESTIMATION_KEYS.items():
        node = value_at(cfg, path, _ABSENT)
        if name in ("filters", "keep_series") or node is _ABSENT:
            continue
        if name == "model":
            values[name] = from_node(WindowConfig, node, path, others=EDGE_KEYS[path])
        else:
            values[name] = convert(node, hints[name], path)
    values["filters"] = _variants(cfg, values.get("primary", default.primary), default)
    least = value_at(cfg, "model.min_history_s")
    if least is not None:  # the record the model needs before the segment
        history = values.get("history_s", default.history_s)
        values["history_s"] = max(history, convert(least, float, "model.min_history_s"))
    values["keep_series"] = series_from_cfg(cfg, samples) if samples is not None else True
    return EstimationConfig(**values)


_ABSENT = object()


def _keys_in(group: str) -> list[str]:
    """The keys of ``group`` that are EstimationConfig fields."""
    return [p.partition(".")[2] for p in ESTIMATION_KEYS.values() if p.startswith(group + ".")]


def _variants(cfg: DictConfig, primary: str, default) -> tuple:
    """The presets of ``filter.variants`` and the primary with the filter group's constants."""
    from workbench.filters import FilterSettings
    from workbench.filters.settings import preset

    listed = value_at(cfg, "filter.variants")
    if listed is None:
        names = [f.name for f in default.filters]
    else:
        names = list(convert(listed, tuple[str, ...], "filter.variants"))
    if primary not in names:  # the primary always runs
        names.append(primary)
    shared = [n for n in init_fields(FilterSettings) if n not in PRESET_FIELDS]
    constants = node_values(
        FilterSettings, cfg.get("filter"), "filter", fields=shared, others=_keys_in("filter")
    )
    return tuple(preset(name, **constants) for name in names)
