"""Structured configs: conf/ keys are the dataclasses' fields, their defaults written once.

* the schema Hydra composes first holds exactly the dataclasses' defaults, and the default
  composition builds the default dataclasses;
* no group option repeats a default it does not override;
* every dataclass field has its key in the composed config, every key is a field or a listed
  edge-only key, and a value set under a key reaches its field;
* a bad value or an unknown key is one sentence naming ``group.key``.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Mapping, Sequence
from pathlib import Path

import pytest
from hydra import compose, initialize_config_dir
from hydra.core.config_store import ConfigStore
from omegaconf import OmegaConf

from workbench.baselines import BaselineSettings
from workbench.config import (
    EDGE_KEYS,
    ESTIMATION_KEYS,
    PRESET_FIELDS,
    conf_dir,
    estimation_config_from_cfg,
    from_node,
    node_values,
    schema,
    sensors_from_cfg,
)
from workbench.data import SensorModel
from workbench.errors import ConfigError
from workbench.estimate import EstimationConfig
from workbench.filters import FilterSettings
from workbench.models.windowed import WindowConfig

CONF = Path(conf_dir())
#: The groups whose keys are the fields of one dataclass (the filter group: its constants).
DATACLASS_GROUPS = {
    "model": WindowConfig,
    "sensors": SensorModel,
    "baseline": BaselineSettings,
    "filter": FilterSettings,
}


def composed(overrides=(), name="config"):
    with initialize_config_dir(str(CONF), version_base=None):
        return compose(name, overrides=list(overrides))


def _fields(group: str) -> list[str]:
    names = [f.name for f in dataclasses.fields(DATACLASS_GROUPS[group]) if f.init]
    if group == "filter":
        names = [n for n in names if n not in PRESET_FIELDS]
    return names


def _default(cls, name: str):
    f = next(f for f in dataclasses.fields(cls) if f.name == name)
    value = f.default_factory() if f.default is dataclasses.MISSING else f.default  # type: ignore[misc]
    return list(value) if isinstance(value, tuple) else value


def test_the_stored_schema_holds_the_dataclasses_defaults():
    stored = ConfigStore.instance().load("schema.yaml").node
    assert OmegaConf.to_container(stored) == schema()
    for group, cls in DATACLASS_GROUPS.items():
        for name in [f.name for f in dataclasses.fields(cls) if f.init]:
            if group == "filter" and name in PRESET_FIELDS:
                continue
            default = _default(cls, name)
            assert stored[group][name] == default, f"{group}.{name}"
    for name, path in ESTIMATION_KEYS.items():
        group, _, key = path.partition(".")
        if key and name != "filters":
            assert stored[group][key] == _default(EstimationConfig, name), path
    assert list(stored.filter.variants) == [f.name for f in EstimationConfig().filters]


@pytest.mark.parametrize("name", ["config", "tune"])
def test_the_default_composition_builds_the_default_dataclasses(name):
    cfg = composed(name=name)
    assert estimation_config_from_cfg(cfg) == EstimationConfig()
    assert sensors_from_cfg(cfg.sensors) == SensorModel()


def _group_options():
    for group in ("model", "filter", "protocol", "case", "sensors"):
        for path in sorted((CONF / group).glob("*.yaml")):
            yield group, path


def _own_and_inherited(group: str, path: Path) -> tuple[dict, dict]:
    """A group option's own keys, and what its defaults list (and the schema) give them."""
    raw = OmegaConf.to_container(OmegaConf.load(path)) or {}
    base = dict(schema().get(group, {}))
    for parent in raw.pop("defaults", []):
        if isinstance(parent, str) and parent != "_self_":
            own, inherited = _own_and_inherited(group, CONF / group / f"{parent}.yaml")
            base.update({**inherited, **own})
    return raw, base


@pytest.mark.parametrize(
    ("group", "path"), list(_group_options()), ids=[f"{g}/{p.stem}" for g, p in _group_options()]
)
def test_no_group_option_repeats_a_default_it_does_not_override(group, path):
    own, base = _own_and_inherited(group, path)
    repeated = [f"{group}.{k}: {v!r}" for k, v in own.items() if k in base and base[k] == v]
    assert not repeated, f"{path.name} repeats defaults: {repeated}"
    unknown = [k for k in own if k not in base]
    assert not unknown, f"{path.name} sets keys that are no setting: {unknown}"


def test_the_primary_configs_repeat_no_default():
    for name in ("config", "tune"):
        raw = OmegaConf.to_container(OmegaConf.load(CONF / f"{name}.yaml"))
        assert not set(raw) & set(schema()), f"{name}.yaml sets schema groups itself"  # type: ignore[arg-type]


def test_every_field_has_its_key_and_every_key_is_a_field_or_edge_only():
    cfg = composed()
    for group in DATACLASS_GROUPS:
        keys = set(cfg[group])
        fields = set(_fields(group))
        others = set(EDGE_KEYS.get(group, ())) | {
            p.partition(".")[2] for p in ESTIMATION_KEYS.values() if p.startswith(group + ".")
        }
        assert fields <= keys, f"{group}: fields without a key {fields - keys}"
        assert keys <= fields | others, f"{group}: keys without a field {keys - fields - others}"
    est_fields = {f.name for f in dataclasses.fields(EstimationConfig)}
    assert set(ESTIMATION_KEYS) == est_fields
    for path in ESTIMATION_KEYS.values():
        assert OmegaConf.select(cfg, path, default="<absent>") != "<absent>", path
    for group in ("protocol", "case", "experiment"):  # no dataclass of their own
        meant = {p.partition(".")[2] for p in ESTIMATION_KEYS.values() if p.startswith(group + ".")}
        assert set(cfg[group]) == meant | set(EDGE_KEYS.get(group, ())), group


def _marker(hint, default):
    """A value of the field's type that differs from its default."""
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        return _marker(next(a for a in args if a is not type(None)), default)
    if hint is bool:
        return not default
    if hint is int:
        return (default or 0) + 7
    if hint is float:
        return (default or 0.0) + 0.125
    if hint is str:
        return f"{default}-x"
    if origin in (tuple, Sequence):
        return (7,) if args[0] is int else ("PtfmHeave",)
    if origin is Mapping:
        return {"PtfmHeave": 0.25}
    raise AssertionError(f"no marker for {hint}")


@pytest.mark.parametrize("group", sorted(DATACLASS_GROUPS))
def test_a_value_under_each_key_reaches_its_field(group):
    cls = DATACLASS_GROUPS[group]
    hints = typing.get_type_hints(cls)
    names = [f.name for f in dataclasses.fields(cls) if f.init]
    if group == "filter":
        names = [n for n in names if n not in PRESET_FIELDS]
    wanted = {n: _marker(hints[n], _default(cls, n)) for n in names}
    node = OmegaConf.create({n: list(v) if isinstance(v, tuple) else v for n, v in wanted.items()})
    assert node_values(cls, node, group, fields=names) == wanted  # (node_values: no checks)


def test_every_estimation_field_is_set_from_its_key():
    overrides = {
        "filter.primary": "kf",
        "filter.variants": "[kf,stf]",
        "filter.smoother": "false",
        "filter.coordinates": "reduced",
        "filter.q0_scale": "2.0",
        "filter.r0_scale": "3.0",
        "protocol.identify_on": "truth",
        "protocol.train_s": "700.0",
        "case.history_s": "30.0",
        "case.segment_s": "20.0",
        "baseline.oracle": "true",
        "experiment.q0_noise_correction": "false",
        "experiment.horizons_s": "[1.0,2.0]",
        "experiment.forecast_stride_s": "0.5",
        "experiment.diagnostics": "false",
        "series": "none",
        "model.rank": "8",
    }
    cfg = composed([f"{k}={v}" for k, v in overrides.items()])
    est = estimation_config_from_cfg(cfg, ["S5"])
    default = EstimationConfig()
    changed = {
        f.name for f in dataclasses.fields(est) if getattr(est, f.name) != getattr(default, f.name)
    }
    assert changed == set(ESTIMATION_KEYS)  # every field moved by its key, and only by it
    assert est.model.rank == 8 and est.baseline.oracle and est.keep_series is False
    assert [f.name for f in est.filters] == ["kf", "stf"] and est.protocol == "truth"


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["model.rank=abc"], "model.rank must be an integer, got 'abc'."),
        (["+model.foo=1"], "unknown setting model.foo;"),
        (["model.input_lags=[0,x]"], "model.input_lags[1] must be an integer, got 'x'."),
        (["filter.variants=kf"], "filter.variants must be a list of strings, got 'kf'."),
        (["filter.alpha=true"], "filter.alpha must be a number, got True."),
        (["+filter.fading=false"], "unknown setting filter.fading;"),
        (["+protocol.train=1"], "unknown setting protocol.train (did you mean 'train_s'?)"),
        (["baseline.naive=1"], "baseline.naive must be true or false, got 1."),
        (["baseline.kinematic_q=0"], "baseline.kinematic_q must be a positive number"),
        (["experiment.horizons_s=soon"], "experiment.horizons_s must be a list of numbers"),
        (["protocol.identify_on=???"], "protocol.identify_on has no value (???)"),
        (["sensors.layout=PtfmHeave"], "sensors.layout must be a list of strings"),
        (["sensors.physical_sigma=3"], "sensors.physical_sigma must be a mapping"),
    ],
)
def test_a_bad_value_or_an_unknown_key_is_one_sentence_naming_it(overrides, message):
    cfg = composed(overrides)
    with pytest.raises(ConfigError) as err:
        estimation_config_from_cfg(cfg)
        sensors_from_cfg(cfg.sensors)
    assert message in str(err.value) and str(err.value).count(". ") == 0


def test_from_node_builds_a_dataclass_and_keeps_the_defaults_of_what_is_not_set():
    assert from_node(SensorModel, {"noise": 1, "layout": ["PtfmHeave"]}, "sensors") == (
        SensorModel(noise=1.0, layout=("PtfmHeave",))
    )
    assert from_node(BaselineSettings, None, "baseline") == BaselineSettings()


def test_every_key_of_the_openfast_data_group_reaches_its_source(tmp_path):
    from workbench.config.build import source_from_cfg

    (tmp_path / "DLC1.out").write_text("")  # a folder of per-DLC files: the paper's matrix
    keys = {
        "dir": str(tmp_path),
        "pattern": "{dlc}.out",
        "channel_map": {"Wind1VelX": "RtVAvgxh"},
        "angular_rates": "inertial",
    }
    overrides = [f"data.dir={tmp_path}", "data.pattern='{dlc}.out'"]
    overrides += ["data.channel_map={Wind1VelX:RtVAvgxh}", "data.angular_rates=inertial"]
    cfg = composed(["data=openfast", *overrides])
    src = source_from_cfg(cfg.data)
    assert {k: getattr(src, k) for k in keys} == keys
    with pytest.raises(ConfigError, match="data.angular_rates must be 'euler' or 'inertial'"):
        source_from_cfg(
            composed(["data=openfast", f"data.dir={tmp_path}", "data.angular_rates=body"]).data
        )


def test_the_key_lists_of_the_edge_groups_are_the_keys_of_conf():
    from workbench.config.build import DATA_KEYS
    from workbench.config.schema import ANALYSIS_KEYS, GROUPS, RUN_KEYS
    from workbench.tune.plan import STUDY_KEYS, TUNE_KEYS

    for source, keys in DATA_KEYS.items():
        assert set(OmegaConf.load(CONF / "data" / f"{source}.yaml")) == set(keys), source
    assert set(OmegaConf.load(CONF / "study" / "default.yaml")) == set(STUDY_KEYS)
    cfg = composed()
    assert set(cfg) == {"data", *GROUPS, *RUN_KEYS} and set(cfg.analysis) == set(ANALYSIS_KEYS)
    assert set(composed(name="tune")) == set(TUNE_KEYS)


@pytest.mark.parametrize(
    ("overrides", "message"),
    [
        (["+seriess=all"], "unknown setting seriess (did you mean 'series'"),
        (["+data.curent=0.5"], "unknown setting data.curent (did you mean 'current'"),
        (
            ["+analysis.rank_seed=2"],
            "unknown setting analysis.rank_seed (did you mean 'rank_seeds'",
        ),
        (["data.use_cache='false'"], "data.use_cache must be true or false, got 'false'."),
    ],
)
def test_an_unknown_key_of_the_data_analysis_or_top_level_is_refused(overrides, message):
    from workbench.config import check_run_keys, source_from_cfg

    cfg = composed(overrides)
    with pytest.raises(ConfigError) as err:
        check_run_keys(cfg)
        source_from_cfg(cfg.data)
    assert message in str(err.value) and str(err.value).count(". ") == 0


def test_auto_series_keeps_the_showcase_samples_or_else_the_first_three():
    from workbench.config import series_from_cfg

    cfg = composed()
    assert series_from_cfg(cfg, ["S1", "S2"]) is True
    assert series_from_cfg(cfg, [f"S{i}" for i in range(1, 33)]) == ("S1", "S5", "S6")
    own = [f"run_{i}" for i in range(6)]  # a catalogue of your own runs
    assert series_from_cfg(cfg, own) == ("run_0", "run_1", "run_2")
    assert series_from_cfg(composed(["series=none"]), own) is False
