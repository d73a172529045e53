"""From Hydra configs to the workbench's plain objects (the edge layer).

Shared by the entry points (``python -m workbench``, ``python -m workbench.tune``,
``python -m workbench.runs``): every setting is converted and validated here, with one clear
sentence per bad value, so the numerical layers only see dataclasses and plain values.

Structured configs: the keys of ``conf/`` are the dataclasses' field names and their defaults
are written once, in the dataclasses.

* :mod:`.schema` — where each field lives (``model`` = WindowConfig, ``filter`` = the
  FilterSettings constants, ``sensors`` = SensorModel, ``baseline`` = BaselineSettings, the
  rest of EstimationConfig by :data:`ESTIMATION_KEYS`; the keys that are no field in
  :data:`EDGE_KEYS`), and the ConfigStore node ``schema`` of every key with its default that
  the primary configs compose first.
* :mod:`.convert` — one generic conversion: :func:`from_node` builds a dataclass from a config
  node by its fields, each converted by its annotation (:func:`convert`; numbers by the rules
  of :func:`num`), an unknown key or a bad value refused in one sentence naming
  ``group.key``.
* :mod:`.build` — the data source, samples, sensor model and :func:`estimation_config_from_cfg`.
* :mod:`.app` — the conf/ folder, its resolvers, :func:`science_of` (the job hash), and
  :func:`run_hydra_app` / :func:`one_sentence` (composition errors as one sentence, exit 2).

The user-facing keys are the paper's words (``model.window``, ``model.rank``,
``filter.alpha``); where a field would read differently the code follows the config.
``protocol.identify_on`` is the one setting of what the windows are built from (the W-DMD
settings have no source of their own).
"""

from workbench.config.app import (
    OUTPUT_KEYS,
    conf_dir,
    one_sentence,
    run_hydra_app,
    science_of,
)
from workbench.config.build import (
    SHOWCASE,
    activate_catalogue,
    check_run_keys,
    estimation_config_from_cfg,
    samples_from_cfg,
    sensors_from_cfg,
    series_from_cfg,
    source_from_cfg,
)
from workbench.config.convert import check_keys, convert, from_node, node_values, num
from workbench.config.schema import (
    EDGE_KEYS,
    ESTIMATION_KEYS,
    PRESET_FIELDS,
    register_schema,
    schema,
)

register_schema()

__all__ = [
    "EDGE_KEYS",
    "ESTIMATION_KEYS",
    "OUTPUT_KEYS",
    "PRESET_FIELDS",
    "SHOWCASE",
    "activate_catalogue",
    "check_keys",
    "check_run_keys",
    "conf_dir",
    "convert",
    "estimation_config_from_cfg",
    "from_node",
    "node_values",
    "num",
    "one_sentence",
    "register_schema",
    "run_hydra_app",
    "samples_from_cfg",
    "schema",
    "science_of",
    "sensors_from_cfg",
    "series_from_cfg",
    "source_from_cfg",
]
