"""Unit spellings of OpenFAST output files and their conversion to the schema's units."""

from __future__ import annotations

import math
import re

from workbench.errors import DataError

_D = 180.0 / math.pi
#: Normalized unit spelling -> (dimension, factor to the dimension's reference unit).
_UNITS: dict[str, tuple[str, float]] = {
    "s": ("time", 1.0),
    "m": ("length", 1.0),
    "mm": ("length", 1e-3),
    "cm": ("length", 1e-2),
    "km": ("length", 1e3),
    "deg": ("angle", 1.0),
    "rad": ("angle", _D),
    "m/s": ("velocity", 1.0),
    "mm/s": ("velocity", 1e-3),
    "km/h": ("velocity", 1 / 3.6),
    "deg/s": ("angular velocity", 1.0),
    "rad/s": ("angular velocity", _D),
    "rpm": ("angular velocity", 6.0),
    "m/s^2": ("acceleration", 1.0),
    "deg/s^2": ("angular acceleration", 1.0),
    "rad/s^2": ("angular acceleration", _D),
    "rpm/s": ("angular acceleration", 6.0),
    "N": ("force", 1e-3),
    "kN": ("force", 1.0),
    "MN": ("force", 1e3),
    "Nm": ("moment", 1e-3),
    "kNm": ("moment", 1.0),
    "MNm": ("moment", 1e3),
    "W": ("power", 1e-3),
    "kW": ("power", 1.0),
    "MW": ("power", 1e3),
    "-": ("dimensionless", 1.0),
}
# Case-insensitive fallback, without spellings where case decides mega vs milli.
_UNITS_LOWER = {k.lower(): v for k, v in _UNITS.items() if k.lower() not in {"mn", "mnm", "mw"}}


def normalize_unit(unit: str) -> str:
    """One spelling per unit: ``(kN-m)``, ``kN·m``, ``kN m`` -> ``kNm``; ``m/sec2`` -> ``m/s^2``.

    Parameters
    ----------
    unit : str
        A unit as a file or the schema writes it, with or without parentheses or brackets.

    Returns
    -------
    str
        The normalized spelling (``"-"`` and ``""`` are kept as they are).
    """
    s = unit.strip()
    if len(s) >= 2 and s[0] + s[-1] in ("()", "[]"):
        s = s[1:-1].strip()
    if s in ("-", ""):
        return s
    s = s.replace("sec", "s").replace("°", "deg").replace("**", "^")
    s = re.sub(r"[\s·⋅\-*.]", "", s)  # kN·m, kN-m, kN*m, kN.m, kN m -> kNm
    if s.endswith("/s2"):
        s = s[:-1] + "^2"
    s = {"degrees": "deg", "degree": "deg"}.get(s.lower(), s)
    return s


def unit_info(unit: str) -> tuple[str, float] | None:
    """The dimension of a unit and its factor to the dimension's reference unit.

    Parameters
    ----------
    unit : str
        Any spelling :func:`normalize_unit` understands.

    Returns
    -------
    (str, float) or None
        ``(dimension, factor)``, e.g. ``("angle", 57.29...)`` for ``rad``; None for an
        unknown unit.
    """
    s = normalize_unit(unit)
    return _UNITS.get(s) or _UNITS_LOWER.get(s.lower())


def unit_factor(from_unit: str, to_unit: str) -> float:
    """Factor that converts values in ``from_unit`` to ``to_unit``.

    Parameters
    ----------
    from_unit, to_unit : str
        Unit spellings as OpenFAST writes them (``"rad"``, ``"rad/s"``, ``"kN-m"``, ``"kN·m"``,
        ``"kNm"``, ``"m/sec^2"``, ``"W"``, ...) or as the schema gives them (``"kN m"``).

    Returns
    -------
    float
        Multiply a value in ``from_unit`` by this to get it in ``to_unit``.

    Raises
    ------
    DataError
        If a unit is unknown or the two are of different dimensions.

    Notes
    -----
    ``rpm`` is an angular velocity (1 rpm = 6 deg/s), so ``rad/s`` converts to ``rpm`` by
    60 / (2 pi) and to ``deg/s`` by 180 / pi.
    """
    src, dst = unit_info(from_unit), unit_info(to_unit)
    for u, info in ((from_unit, src), (to_unit, dst)):
        if info is None:
            raise DataError(
                f"unknown unit {u!r}; expected one of {', '.join(sorted(_UNITS))} "
                "(or a spelling variant such as kN-m, kN·m, m/sec)."
            )
    assert src is not None and dst is not None
    if src[0] != dst[0]:
        raise DataError(
            f"unit {from_unit!r} ({src[0]}) cannot be converted to {to_unit!r} ({dst[0]})."
        )
    return src[1] / dst[1]
