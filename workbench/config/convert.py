"""One generic conversion from config nodes to the workbench's dataclasses.

:func:`from_node` builds a dataclass from a config node by its fields: each key is a field
name, converted to the field's annotation by :func:`convert` — ``int``, ``float``, ``bool``,
``str``, optional (``X | None``), tuples and sequences (a list in YAML), mappings, and nested
dataclasses — with the rules of :func:`num` for numbers: an integer-valued float is an int,
a bool is never a number and a number never a bool. A key that is no field, or a value of the
wrong kind, is one :class:`~workbench.errors.ConfigError` sentence naming ``group.key``; what
the dataclass itself validates (ranges, choices) it refuses in its own words.
"""

from __future__ import annotations

import dataclasses
import types
import typing
from collections.abc import Iterable, Mapping, Sequence

from omegaconf import DictConfig, ListConfig, OmegaConf

from workbench.errors import ConfigError, close_matches

_WHAT = {int: "an integer", float: "a number", bool: "true or false", str: "a string"}
_ITEMS = {int: "integers", float: "numbers", bool: "booleans", str: "strings"}


def scalar(value: object, kind: type, where: str):
    """``value`` as ``kind`` (int, float or bool) by the rules of :func:`num`.

    Parameters
    ----------
    value : object
        The config value.
    kind : {int, float, bool}
        Wanted type.
    where : str
        Its dotted key, for the error (``model.rank``).

    Returns
    -------
    int, float or bool

    Raises
    ------
    ConfigError
        ``<where> must be an integer|a number|true or false, got <value>.``
    """
    try:
        if kind is bool:
            if isinstance(value, bool):
                return value
            raise TypeError
        if isinstance(value, bool | DictConfig | ListConfig | dict | list):
            raise TypeError
        if kind is int:
            if isinstance(value, float) and not value.is_integer():
                raise TypeError
            return int(value)  # type: ignore[arg-type]
        return float(value)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        raise ConfigError(f"{where} must be {_WHAT[kind]}, got {value!r}.") from None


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
    return scalar(node, kind, path)


def convert(value: object, hint: object, where: str):
    """A config value as the field annotation ``hint`` says (module docstring).

    Parameters
    ----------
    value : object
        The config value (a scalar, ``ListConfig``, ``DictConfig`` or plain container).
    hint : type or typing annotation
        The field's resolved annotation (``int``, ``float | None``, ``tuple[int, ...]``,
        ``Mapping[str, float] | None``, a dataclass, ...).
    where : str
        Its dotted key, for the errors.

    Returns
    -------
    object
        Tuples for sequences, dicts for mappings, the dataclass for a dataclass.

    Raises
    ------
    ConfigError
        A value of the wrong kind (one sentence naming ``where``).
    TypeError
        An annotation no config value converts to (a programming error).
    """
    origin, args = typing.get_origin(hint), typing.get_args(hint)
    if origin in (typing.Union, types.UnionType):
        if value is None and type(None) in args:
            return None
        rest = [a for a in args if a is not type(None)]
        if len(rest) != 1:
            raise TypeError(f"no conversion of a config value to {hint} ({where})")
        return convert(value, rest[0], where)
    if hint in (int, float, bool):
        return scalar(value, hint, where)  # type: ignore[arg-type]
    if hint is str:
        if value is None or isinstance(value, DictConfig | ListConfig | dict | list):
            raise ConfigError(f"{where} must be a string, got {_shown(value)}.")
        return str(value)
    if origin in (tuple, Sequence, list) and args:
        return _items(value, args[0], where)
    if hint is dict or origin in (dict, Mapping):
        return _mapping(value, args[1] if args else object, where)
    if isinstance(hint, type) and dataclasses.is_dataclass(hint):
        return from_node(hint, value, where)
    if hint is object:
        return _plain(value)
    raise TypeError(f"no conversion of a config value to {hint} ({where})")


def _items(value: object, item: object, where: str) -> tuple:
    if not isinstance(value, ListConfig | list | tuple):
        what = _ITEMS.get(item, "values")  # type: ignore[call-overload]
        raise ConfigError(f"{where} must be a list of {what}, got {_shown(value)}.")
    return tuple(convert(v, item, f"{where}[{i}]") for i, v in enumerate(value))


def _mapping(value: object, item: object, where: str) -> dict:
    if not isinstance(value, DictConfig | dict):
        raise ConfigError(f"{where} must be a mapping (key: value), got {_shown(value)}.")
    return {str(k): convert(v, item, f"{where}.{k}") for k, v in value.items()}


def _plain(value: object) -> object:
    if isinstance(value, DictConfig | ListConfig):
        return OmegaConf.to_container(value, resolve=True)
    return value


def _shown(value: object) -> str:
    return repr(_plain(value))


def node_values(
    cls: type,
    node: object,
    where: str,
    *,
    fields: Iterable[str] | None = None,
    others: Iterable[str] = (),
) -> dict:
    """The converted values of the fields of ``cls`` that ``node`` sets.

    Parameters
    ----------
    cls : type
        A dataclass.
    node : DictConfig, dict or None
        The config node (None: nothing set).
    where : str
        The node's dotted key (``model``), for the errors.
    fields : iterable of str, optional
        The fields taken from the node (default: every init field of ``cls``).
    others : iterable of str
        Keys of the node that belong to someone else (read elsewhere, left alone here).

    Returns
    -------
    dict
        Field name -> converted value, for the fields the node sets.

    Raises
    ------
    ConfigError
        A key that is neither a field nor one of ``others``, or a value of the wrong kind.
    """
    if node is None:
        return {}
    hints = typing.get_type_hints(cls)
    names = list(fields) if fields is not None else init_fields(cls)
    check_keys(node, where, [*names, *others])
    keys = list(node.keys())  # (``k in node`` is False for a value of ???)
    return {k: convert(_get(node, k, where), hints[k], f"{where}.{k}") for k in names if k in keys}


def value_at(cfg: DictConfig, path: str, default: object = None) -> object:
    """The config value at a dotted ``path``, or ``default`` where there is none.

    Parameters
    ----------
    cfg : DictConfig
        The composed configuration.
    path : str
        Dotted key (``protocol.identify_on``).
    default : object
        Returned when a group on the way or the key itself is absent.

    Returns
    -------
    object

    Raises
    ------
    ConfigError
        The key is there but has no value (``???``).
    """
    parent_path, _, key = path.rpartition(".")
    parent = OmegaConf.select(cfg, parent_path, default=None) if parent_path else cfg
    if not isinstance(parent, DictConfig) or key not in parent.keys():
        return default
    return _get(parent, key, parent_path)


def _get(node: DictConfig | dict, key: str, where: str) -> object:
    full = f"{where}.{key}" if where else key
    if isinstance(node, DictConfig) and OmegaConf.is_missing(node, key):
        raise ConfigError(f"{full} has no value (???); set it: {full}=<value>.")
    return node[key]


def check_keys(node: object, where: str, known: Iterable[str]) -> None:
    """Refuse a config group that is no mapping, or a key of it that is not ``known``.

    Parameters
    ----------
    node : DictConfig or dict
        The config group.
    where : str
        Its dotted key ("" for the top level of a configuration).
    known : iterable of str
        Its keys.

    Raises
    ------
    ConfigError
        ``unknown setting <where>.<key> (did you mean ...?); <where> has ...``.
    """
    if not isinstance(node, DictConfig | dict):
        raise ConfigError(f"{where} must be a group of settings (key: value), got {node!r}.")
    known = list(known)
    for key in node:
        if key not in known:
            raise ConfigError(
                f"unknown setting {f'{where}.' if where else ''}{key}"
                f"{close_matches(str(key), known)}; {where or 'the top level'} has "
                f"{', '.join(known)}."
            )


def from_node(cls: type, node: object, where: str, *, others: Iterable[str] = (), **fixed):
    """Build the dataclass ``cls`` from a config node by its fields (module docstring).

    Parameters
    ----------
    cls : type
        A dataclass.
    node : DictConfig, dict or None
        The config node (None: the dataclass's defaults).
    where : str
        The node's dotted key (``sensors``), for the errors.
    others : iterable of str
        Keys of the node that are no field (read by the caller).
    **fixed
        Fields set by the caller instead of the node.

    Returns
    -------
    object
        The dataclass; fields the node does not set keep their defaults.

    Raises
    ------
    ConfigError
        An unknown key, a value of the wrong kind, or what the dataclass refuses.
    """
    names = [n for n in init_fields(cls) if n not in fixed]
    return cls(**node_values(cls, node, where, fields=names, others=others), **fixed)


def init_fields(cls: type) -> list[str]:
    """The fields of a dataclass that its constructor takes, in order."""
    return [f.name for f in dataclasses.fields(cls) if f.init]
