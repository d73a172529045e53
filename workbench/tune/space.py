"""The search space of a study: parameters, sampling, settings as config values and overrides.

``study.space`` maps a short parameter name (used by Optuna and the plots) to the config path
it sets, its type (float, int, categorical), bounds or choices, log scale, and conditions
(``when``: sampled only where other settings have given values). :func:`parse_space` checks
it against the experiment config in one sentence per fault; :func:`suggest` samples a trial's
settings; :func:`with_values` and :func:`overrides_string` turn them into a config and a
command line. Every parameter's *default* is its configured (the paper's) value:
:func:`default_params` makes them the study's trial 0.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass, field

from omegaconf import DictConfig, OmegaConf

from workbench.errors import ConfigError, close_matches

log = logging.getLogger("workbench")
TYPES = ("float", "int", "categorical")


@dataclass(frozen=True)
class Param:
    """One dimension of the search space.

    Attributes
    ----------
    name : str
        Optuna parameter name (short, for plots).
    key : str
        Config path it sets (``filter.alpha``).
    type : {"float", "int", "categorical"}
    low, high : float, optional
        Bounds (float, int).
    log : bool
        Log-uniform sampling.
    choices : tuple, optional
        Categorical choices.
    when : dict
        Conditions ``{config path: value}``: the parameter is sampled only when every other
        sampled (or configured) setting matches.
    default : object
        The configured value (the paper's), used for the default-settings evaluation.
    """

    name: str
    key: str
    type: str
    low: float | None = None
    high: float | None = None
    log: bool = False
    choices: tuple | None = None
    when: dict = field(default_factory=dict)
    default: object = None


def setting(cfg: DictConfig, key: str):
    """The value at a dotted key of a config, or ``_MISSING`` where it is not a setting.

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    key : str
        Dotted key (``filter.alpha``).

    Returns
    -------
    object
    """
    node: object = cfg
    for part in key.split("."):
        if not isinstance(node, DictConfig) or part not in node:
            return _MISSING
        node = node[part]
    return node


_MISSING = object()


def parse_space(space: dict, cfg: DictConfig) -> list[Param]:
    """Validate a study's search space against the experiment config.

    Parameters
    ----------
    space : dict
        ``{name: {key, type, low, high, log, choices, when}}``; a None entry is dropped.
    cfg : DictConfig
        The experiment configuration the keys refer to.

    Returns
    -------
    list of Param

    Raises
    ------
    ConfigError
        One sentence naming the malformed entry.
    """
    if isinstance(space, DictConfig):
        space = OmegaConf.to_container(space, resolve=True)  # type: ignore[assignment]
    if not isinstance(space, dict) or not space:
        raise ConfigError("study.space must be a non-empty mapping of parameter names.")
    out = []
    keys = _all_keys(cfg)
    for name, spec in space.items():
        if spec is None:
            continue
        where = f"search space entry {name!r}"
        if isinstance(spec, DictConfig):
            spec = OmegaConf.to_container(spec, resolve=True)
        if not isinstance(spec, dict):
            raise ConfigError(f"{where} must be a mapping with key and type, got {spec!r}.")
        unknown = set(spec) - {"key", "type", "low", "high", "log", "choices", "when"}
        if unknown:
            raise ConfigError(f"{where} has unknown field(s) {sorted(unknown)}.")
        key, typ = spec.get("key"), spec.get("type")
        if not isinstance(key, str) or setting(cfg, key) is _MISSING:
            raise ConfigError(
                f"{where}: key {key!r} is not a setting of the experiment"
                f"{close_matches(str(key), keys)}."
            )
        if typ not in TYPES:
            raise ConfigError(f"{where}: type must be one of {', '.join(TYPES)}, got {typ!r}.")
        default = setting(cfg, key)
        when = spec.get("when") or {}
        if not isinstance(when, dict) or any(setting(cfg, k) is _MISSING for k in when):
            raise ConfigError(f"{where}: when must map existing settings to values, got {when!r}.")
        if typ == "categorical":
            choices = spec.get("choices")
            if not isinstance(choices, list | tuple) or not choices:
                raise ConfigError(
                    f"{where}: a categorical parameter needs a non-empty choices list."
                )
            out.append(
                Param(name, key, typ, choices=tuple(choices), when=dict(when), default=default)
            )
            continue
        low, high, lg = spec.get("low"), spec.get("high"), bool(spec.get("log", False))
        for b, v in (("low", low), ("high", high)):
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise ConfigError(f"{where}: {b} must be a finite number, got {v!r}.")
        if typ == "int" and not (float(low).is_integer() and float(high).is_integer()):
            raise ConfigError(f"{where}: an int parameter needs integer bounds, got {low}, {high}.")
        if not low < high:
            raise ConfigError(f"{where}: low ({low}) must be below high ({high}).")
        if lg and low <= 0:
            raise ConfigError(f"{where}: a log-scale parameter needs low > 0, got {low}.")
        out.append(
            Param(name, key, typ, float(low), float(high), lg, when=dict(when), default=default)
        )
    if not out:
        raise ConfigError("study.space has no parameters left (all entries are null).")
    return out


def _all_keys(cfg: DictConfig, prefix: str = "") -> list[str]:
    out = []
    for k, v in cfg.items():
        path = f"{prefix}{k}"
        out.append(path)
        if isinstance(v, DictConfig):
            out += _all_keys(v, path + ".")
    return out


def suggest(trial, params: list[Param], cfg: DictConfig) -> dict[str, object]:
    """Sample a trial's settings (conditional parameters only where their condition holds).

    Parameters
    ----------
    trial : optuna.Trial
        The trial.
    params : list of Param
        The search space.
    cfg : DictConfig
        The experiment config (the values of settings that are not searched).

    Returns
    -------
    dict
        Config path to value.
    """
    values: dict[str, object] = {}
    for p in params:
        if any(str(values.get(k, setting(cfg, k))) != str(v) for k, v in p.when.items()):
            continue
        if p.type == "categorical":
            values[p.key] = trial.suggest_categorical(p.name, list(p.choices))
        elif p.type == "int":
            values[p.key] = trial.suggest_int(p.name, int(p.low), int(p.high), log=p.log)
        else:
            values[p.key] = trial.suggest_float(p.name, p.low, p.high, log=p.log)
    return values


def with_values(cfg: DictConfig, values: dict[str, object]) -> DictConfig:
    """A copy of ``cfg`` with the given settings (config paths) replaced.

    Parameters
    ----------
    cfg : DictConfig
        The configuration (resolved into the copy).
    values : dict
        Config path to value.

    Returns
    -------
    DictConfig
    """
    out = OmegaConf.create(OmegaConf.to_container(cfg, resolve=True))
    for k, v in values.items():
        OmegaConf.update(out, k, v, merge=False)
    return out


def overrides_string(values: dict[str, object], digits: int | None = None) -> str:
    """The settings as a command line of Hydra overrides.

    Parameters
    ----------
    values : dict
        Config path to value.
    digits : int, optional
        Significant digits of floats (default: exact, the shortest round-trip repr).

    Returns
    -------
    str
    """

    def fmt(v):
        if isinstance(v, float):
            return f"{v:.{digits}g}" if digits else repr(v)
        return str(v)

    return " ".join(f"{k}={fmt(v)}" for k, v in values.items())


def default_params(params: list[Param], base: DictConfig) -> dict | None:
    """The configured (paper's) settings as Optuna parameters, or None outside the space.

    Parameters
    ----------
    params : list of Param
        The search space.
    base : DictConfig
        The experiment config (the conditions of conditional parameters).

    Returns
    -------
    dict or None
        Parameter name to default value; None when a default lies outside its range or choices
        (the defaults are then evaluated beside the study, not as a trial).
    """
    out = {}
    for p in params:
        if p.when and any(str(setting(base, k)) != str(v) for k, v in p.when.items()):
            continue
        v = p.default
        if p.type == "categorical":
            ok = any(type(v) is type(c) and v == c for c in p.choices)
        else:
            ok = (
                isinstance(v, int | float)
                and not isinstance(v, bool)
                and p.low <= v <= p.high
                and (p.type == "float" or float(v).is_integer())
            )
        if not ok:
            log.warning(
                f"the default {p.key}={v!r} lies outside the search space of {p.name!r}: the "
                "defaults are evaluated beside the study, not as its trial 0"
            )
            return None
        out[p.name] = v
    return out
