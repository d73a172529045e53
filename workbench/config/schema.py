"""Where every dataclass field lives in ``conf/``, and the schema of defaults built from them.

The keys of ``conf/`` are the dataclasses' field names:

* ``model`` — :class:`~workbench.models.windowed.WindowConfig`;
* ``filter`` — the constants of :class:`~workbench.filters.FilterSettings`, shared by every
  variant; the variants themselves are named by ``filter.variants`` (presets, which set the
  switches :data:`PRESET_FIELDS`);
* ``sensors`` — :class:`~workbench.data.SensorModel`;
* ``baseline`` — :class:`~workbench.baselines.BaselineSettings`;
* the rest of :class:`~workbench.estimate.EstimationConfig` where :data:`ESTIMATION_KEYS` says
  (``protocol.identify_on`` is its ``protocol``, the one setting of what the windows are built
  from; ``case.history_s``; ``experiment.horizons_s``; ...).

The keys that are no field are listed in :data:`EDGE_KEYS`, with what reads them.

Defaults are written once, in the dataclasses: :func:`schema` turns them into a config node
(every key above with its default), registered in Hydra's ConfigStore as ``schema``; the
primary configs (``conf/config.yaml``, ``conf/tune.yaml``) list it first in their defaults, so
the group options (``conf/model/*.yaml``, ...) keep only what differs from the defaults, and
``python -m workbench --cfg job`` lists every key with its value. The schema holds plain
values, not typed nodes: a bad value is refused by :mod:`workbench.config.convert` in one
sentence naming its key, and the composed values (the job hash) are the ones given.
"""

from __future__ import annotations

import dataclasses

from omegaconf import MISSING

#: The switches of a filter variant: set by its name in ``filter.variants`` (a preset of
#: :data:`workbench.filters.PRESETS`), not by keys of their own; the other fields of
#: FilterSettings are the ``filter`` group's constants, shared by every variant.
PRESET_FIELDS = ("name", "fading", "adapt_q", "noise_scales")

#: The conf/ key of every field of EstimationConfig (a dataclass field: the whole group).
ESTIMATION_KEYS = {
    "model": "model",  # WindowConfig
    "primary": "filter.primary",
    "filters": "filter.variants",  # preset names; the constants are the filter group's
    "smoother": "filter.smoother",
    "coordinates": "filter.coordinates",
    "q0_scale": "filter.q0_scale",
    "r0_scale": "filter.r0_scale",
    "protocol": "protocol.identify_on",
    "offline_train_s": "protocol.train_s",
    "history_s": "case.history_s",  # raised to model.min_history_s
    "segment_s": "case.segment_s",
    "baseline": "baseline",  # BaselineSettings
    "q0_noise_correction": "experiment.q0_noise_correction",
    "horizons_s": "experiment.horizons_s",
    "forecast_stride_s": "experiment.forecast_stride_s",
    "diagnostics": "experiment.diagnostics",
    "keep_series": "series",  # a policy (auto, all, none, ids) in conf/config.yaml, not a default
}

#: Keys of the groups that are no dataclass field (the edge reads them), with their defaults.
EDGE_KEYS: dict[str, dict[str, object]] = {
    "model": {
        "name": MISSING,  # the option's label: run folders, run_model of combined results
        "min_history_s": 0,  # record the method needs before the segment, s (long windows,
        # calibration): case.history_s is raised to it
    },
    "case": {
        "name": MISSING,  # the option's label (run_case)
        "samples": MISSING,  # sample ids, DLC names, all, or a list (samples_from_cfg)
    },
}


#: The schema's groups, in the order of conf/config.yaml's defaults (how ``--cfg job`` lists
#: them).
GROUPS = ("case", "sensors", "model", "filter", "protocol", "baseline", "experiment")

#: The top-level keys of ``conf/config.yaml`` beside ``data`` and the groups (read by
#: ``python -m workbench``), and the keys of its ``analysis`` group (``job=analysis``).
RUN_KEYS = ("job", "analysis", "save", "resume", "series", "sweep_name")
ANALYSIS_KEYS = ("rank_window", "rank_seeds")


def schema() -> dict:
    """Every key of the dataclass groups of ``conf/`` with its default (module docstring).

    Returns
    -------
    dict
        ``{"case": {...}, "sensors": {...}, "model": {...}, "filter": {...},
        "protocol": {...}, "baseline": {...}, "experiment": {...}}``: the fields' defaults as
        plain config values, the edge keys' from :data:`EDGE_KEYS` (``???``: each option sets
        them).
    """
    from workbench.data import SensorModel
    from workbench.estimate import EstimationConfig
    from workbench.filters import FilterSettings

    est, fs = EstimationConfig(), FilterSettings()
    tree: dict = {group: dict(keys) for group, keys in EDGE_KEYS.items()}
    for name, path in ESTIMATION_KEYS.items():
        value = getattr(est, name)
        if name == "keep_series":
            continue
        if name == "filters":
            _put(tree, path, [f.name for f in value])
            shared = (f.name for f in dataclasses.fields(fs) if f.name not in PRESET_FIELDS)
            tree["filter"].update({k: _plain(getattr(fs, k)) for k in shared})
        elif dataclasses.is_dataclass(value):
            tree.setdefault(path, {}).update(_plain(value))  # type: ignore[arg-type]
        else:
            _put(tree, path, _plain(value))
    tree["sensors"] = _plain(SensorModel())
    return {g: _labels_first(tree[g]) for g in GROUPS}


def register_schema() -> None:
    """Store :func:`schema` in Hydra's ConfigStore as ``schema`` (the primary configs' first).

    Registered on import of :mod:`workbench.config`, so launcher workers that unpickle an entry
    point have it too.
    """
    from hydra.core.config_store import ConfigStore

    ConfigStore.instance().store(name="schema", node=schema())


def _plain(value: object) -> object:
    """A default as a config value (tuples as lists, dataclasses as mappings)."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: _plain(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple | list):
        return [_plain(v) for v in value]
    return value


def _put(tree: dict, path: str, value: object) -> None:
    *parents, key = path.split(".")
    for p in parents:
        tree = tree.setdefault(p, {})
    tree[key] = value


def _labels_first(group: dict) -> dict:
    """The option's label and selection keys first, the fields, then the other edge keys."""
    edge = {k for keys in EDGE_KEYS.values() for k in keys}
    first = {k: group[k] for k in ("name", "samples") if k in group}
    last = {k: v for k, v in group.items() if k in edge and k not in first}
    fields = {k: v for k, v in group.items() if k not in first and k not in last}
    return {**first, **fields, **last}
