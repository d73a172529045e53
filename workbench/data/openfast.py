"""Reading real OpenFAST output files (``.out`` text, ``.outb`` binary) into workbench records.

A record is the dataset of :func:`workbench.data.schema.make_record`: the 16 states and 2
inputs of method.md section 1 in canonical units on an exact 40 Hz grid, plus any auxiliary
channels the file has. :func:`read_openfast` reads one file; :func:`openfast_folder_record`
maps a folder of per-DLC files (``DLC1.outb``, ``DLC2.outb``, ...) onto the DLC matrix.

Binary files are decoded here in the layout of ``openfast_io.FAST_output_reader``
(``load_binary_output``, a port of FAST's ``ReadFASTbinary.m``) with the same arithmetic, after
the header has been checked against the file size (a truncated or corrupt file would otherwise
surface as ``struct.error`` or ``MemoryError``); the values are those of ``FASTOutputFile`` to
the bit (tests compare the two on real files of every format). ``openfast_io`` unpacks every
sample into a Python object (a transient of about 180 MiB and 0.2 s for an 1800 s, 26-channel
file, much of it kept by the allocator afterwards); numpy reads the bytes in place.

Text files are parsed here too: ``openfast_io`` decodes them with the locale encoding and, on
a ``UnicodeDecodeError`` (real FAST files write ``kN·m`` with the latin-1 byte 0xb7), falls
back to binary parsing and dies with ``MemoryError``. The text parser decodes UTF-8, else
latin-1, finds the ``Time`` channel-name line and the unit line below it, and gives the same
columns as ``openfast_io`` (``Name_[unit]``, ``sec`` -> ``s``).

Every choice made while reading (which file channel fed which target, unit conversion,
resampling, how each derivative was obtained) is recorded in the dataset and variable
attributes.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import struct
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from importlib import metadata
from pathlib import Path
from typing import Literal

import numpy as np
import pandas as pd
import xarray as xr
from scipy.interpolate import CubicSpline

from workbench.data import schema
from workbench.data.cases import get_case
from workbench.errors import ConfigError, DataError, close_matches

__all__ = [
    "DEFAULT_ALIASES",
    "ChannelMap",
    "openfast_folder_record",
    "read_openfast",
    "read_openfast_channels",
    "split_channel",
    "unit_factor",
]

AngularRates = Literal["euler", "inertial"]

#: Default file channels tried for each target, in order (matching ignores case and the
#: ``_[unit]`` suffix). Synonyms are those of OpenFAST's output lists (ElastoDyn: ``TTDspFA`` =
#: ``YawBrTDxt``, ``RotSpeed`` = ``LSSTipVxa`` = ``LSSTipVxs`` = ``LSSTipV``, ``RotThrust`` =
#: ``LSShftFxa``) and of FAST v7 (``WaveElev``, ``WindVxi``). ``RtVAvgxh`` is the last resort
#: for the hub wind: it is the rotor-averaged wind relative to the moving rotor, not the free
#: wind at a fixed point, and using it is recorded. Derivative targets with no default channel
#: (``TTDspFA_dot``, ``RotSpeed_dot``) come from the differentiator.
DEFAULT_ALIASES: Mapping[str, tuple[str, ...]] = {
    "PtfmSurge": ("PtfmSurge",),
    "PtfmSway": ("PtfmSway",),
    "PtfmHeave": ("PtfmHeave",),
    "PtfmRoll": ("PtfmRoll",),
    "PtfmPitch": ("PtfmPitch",),
    "PtfmYaw": ("PtfmYaw",),
    "TTDspFA": ("TTDspFA", "YawBrTDxt"),
    "RotSpeed": ("RotSpeed", "LSSTipVxa", "LSSTipVxs", "LSSTipV"),
    "PtfmSurge_dot": ("PtfmTVxi",),
    "PtfmSway_dot": ("PtfmTVyi",),
    "PtfmHeave_dot": ("PtfmTVzi",),
    "PtfmRoll_dot": ("PtfmRVxi",),
    "PtfmPitch_dot": ("PtfmRVyi",),
    "PtfmYaw_dot": ("PtfmRVzi",),
    "TTDspFA_dot": (),
    "RotSpeed_dot": (),
    "Wave1Elev": ("Wave1Elev", "WaveElev"),
    "Wind1VelX": ("Wind1VelX", "WindVxi", "RtVAvgxh"),
    "BldPitch1": ("BldPitch1",),
    "GenTq": ("GenTq",),
    "RotThrust": ("RotThrust", "LSShftFxa"),
    "GenPwr": ("GenPwr",),
    "RtVAvgxh": ("RtVAvgxh",),
}

_TARGETS: tuple[str, ...] = schema.STATES + schema.INPUTS + tuple(schema.AUXILIARY)
_REQUIRED: frozenset[str] = frozenset(schema.DISPLACEMENTS + schema.INPUTS)
_DERIVATIVES: tuple[str, ...] = tuple(f"{n}_dot" for n in schema.DISPLACEMENTS)
_ROTATIONS: tuple[str, str, str] = ("PtfmRoll", "PtfmPitch", "PtfmYaw")
_ROTATION_RATES: tuple[str, str, str] = ("PtfmRoll_dot", "PtfmPitch_dot", "PtfmYaw_dot")
_ROTOR_RELATIVE_WIND = "rtvavgxh"
_CENTRAL_DIFFERENCE = "central difference (numpy.gradient, edge_order=2) of {name} at 40 Hz"


# --------------------------------------------------------------------------------------------
# channel map
# --------------------------------------------------------------------------------------------


def _base_name(name: str) -> str:
    return split_channel(name)[0]


@dataclass(frozen=True)
class ChannelMap:
    """Which file channels feed each target of the record, in order of preference.

    Parameters
    ----------
    entries : tuple of (str, tuple of str)
        ``(target, (file channel, ...))`` pairs for every target of :data:`DEFAULT_ALIASES`.
        Build instances with :meth:`from_overrides` rather than directly.
    overridden : frozenset of str
        Targets whose candidates were given by the user: a missing channel is then an error
        even for a derivative or auxiliary target.

    Notes
    -----
    Matching is case-insensitive on the channel name without its ``_[unit]`` suffix; the first
    candidate present in the file wins. A user entry replaces the default candidates of its
    target. An empty list for a derivative or auxiliary target means "do not take it from the
    file" (a derivative then comes from the differentiator).
    """

    entries: tuple[tuple[str, tuple[str, ...]], ...] = field(
        default_factory=lambda: tuple(DEFAULT_ALIASES.items())
    )
    overridden: frozenset[str] = frozenset()

    def __post_init__(self) -> None:
        known = {t for t, _ in self.entries}
        missing = [t for t in _TARGETS if t not in known]
        if missing:
            raise ConfigError(f"a ChannelMap needs candidates for every target; missing {missing}.")

    @classmethod
    def from_overrides(
        cls, overrides: Mapping[str, str | Sequence[str]] | ChannelMap | None = None
    ) -> ChannelMap:
        """Default aliases with the user's entries replacing those of their targets.

        Parameters
        ----------
        overrides : mapping of str to str or sequence of str, ChannelMap, or None
            ``target -> file channel name`` or ``target -> [names, ...]`` (tried in order).
            A ``ChannelMap`` is returned unchanged; ``None`` or ``{}`` gives the defaults.

        Returns
        -------
        ChannelMap

        Raises
        ------
        ConfigError
            For an unknown target, a name that is not a non-empty string, or an empty list for
            a required (displacement or input) target.
        """
        if isinstance(overrides, ChannelMap):
            return overrides
        return cls().with_overrides(overrides or {})

    def with_overrides(self, overrides: Mapping[str, str | Sequence[str]]) -> ChannelMap:
        """Return a copy with ``overrides`` replacing the candidates of their targets.

        Parameters
        ----------
        overrides : mapping of str to str or sequence of str
            As in :meth:`from_overrides`.

        Returns
        -------
        ChannelMap

        Raises
        ------
        ConfigError
            As in :meth:`from_overrides`.
        """
        if not isinstance(overrides, Mapping):
            raise ConfigError(
                f"channel_map must be a mapping of target -> file channel, got "
                f"{type(overrides).__name__}."
            )
        aliases = dict(self.entries)
        done = set(self.overridden)
        for target, value in overrides.items():
            if target not in aliases:
                raise ConfigError(
                    f"channel_map has the unknown target {target!r}"
                    f"{close_matches(str(target), _TARGETS)}; expected one of the 16 states, "
                    f"the 2 inputs or the auxiliary channels {', '.join(schema.AUXILIARY)}."
                )
            names = (value,) if isinstance(value, str) else value
            if not isinstance(names, Sequence) or not all(
                isinstance(n, str) and n.strip() for n in names
            ):
                raise ConfigError(
                    f"channel_map[{target!r}] is {value!r}; expected a file channel name or a "
                    "list of names."
                )
            if not names and target in _REQUIRED:
                raise ConfigError(
                    f"channel_map[{target!r}] is empty; a displacement or input channel needs at "
                    "least one file channel name."
                )
            aliases[target] = tuple(_base_name(n.strip()) for n in names)
            if names:
                done.add(target)
            else:
                done.discard(target)
        return ChannelMap(tuple(aliases.items()), frozenset(done))

    @property
    def aliases(self) -> dict[str, tuple[str, ...]]:
        """Candidates per target as a plain dict."""
        return dict(self.entries)

    def candidates(self, target: str) -> tuple[str, ...]:
        """File channel names tried for ``target``, in order.

        Parameters
        ----------
        target : str
            A state, input or auxiliary channel name.

        Returns
        -------
        tuple of str
        """
        return self.aliases[target]


# --------------------------------------------------------------------------------------------
# units
# --------------------------------------------------------------------------------------------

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


def _normalize_unit(unit: str) -> str:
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


def _unit_info(unit: str) -> tuple[str, float] | None:
    s = _normalize_unit(unit)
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
    src, dst = _unit_info(from_unit), _unit_info(to_unit)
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


_SUFFIX = re.compile(r"^(?P<name>.*?)[_ ]?(?:\[(?P<b>[^\[\]]*)\]|\((?P<p>[^()]*)\))\s*$")


def split_channel(column: str) -> tuple[str, str]:
    """Split a column name like ``PtfmSurge_[m]`` or ``PtfmRoll_(deg)`` into name and unit.

    Parameters
    ----------
    column : str
        A column name of ``FASTOutputFile.toDataFrame()`` or a bare channel name.

    Returns
    -------
    (str, str)
        The channel name and its unit (``""`` when the column has no unit suffix).
    """
    m = _SUFFIX.match(column.strip())
    if not m or not m.group("name"):
        return column.strip(), ""
    unit = m.group("b") if m.group("b") is not None else m.group("p")
    return m.group("name").strip(), unit.strip()


# --------------------------------------------------------------------------------------------
# file reading
# --------------------------------------------------------------------------------------------


def _corrupt(path: Path, why: str, what: str = "it looks truncated or corrupt") -> DataError:
    return DataError(f"could not read OpenFAST file {path}: {what} ({why}).")


def _existing_file(path: str | Path) -> Path:
    p = Path(path).expanduser().resolve()
    if not p.exists():
        raise DataError(f"the OpenFAST file {p} does not exist; expected a .out or .outb file.")
    if not p.is_file():
        raise DataError(f"the OpenFAST path {p} is not a file; expected a .out or .outb file.")
    if p.suffix.lower() not in (".out", ".outb"):
        raise DataError(
            f"the file {p} has the extension {p.suffix!r}; expected an OpenFAST output file "
            "ending in .out (text) or .outb (binary)."
        )
    return p


def _check_outb_layout(p: Path, raw: bytes) -> None:
    """Check an .outb header against the file size (openfast_io trusts it blindly)."""
    size = len(raw)
    try:
        (fid,) = struct.unpack_from("<h", raw, 0)
        off = 2
        if fid not in (1, 2, 3, 4):
            raise _corrupt(p, f"format identifier {fid}; OpenFAST binary files have 1 to 4")
        len_name = 10
        if fid == 4:
            (len_name,) = struct.unpack_from("<h", raw, off)
            off += 2
        n_chan, n_t = struct.unpack_from("<ii", raw, off)
        off += 8 + 16
        if not (1 <= len_name <= 1024 and 1 <= n_chan <= 1_000_000 and n_t >= 0):
            raise _corrupt(
                p,
                f"implausible header: {n_chan} channels, {n_t} samples, names of {len_name} "
                "characters",
            )
        if fid != 3:
            off += 8 * n_chan
        (len_desc,) = struct.unpack_from("<i", raw, off)
        off += 4
        if not 0 <= len_desc <= 1_000_000:
            raise _corrupt(p, f"implausible description length {len_desc}")
    except struct.error:
        raise _corrupt(p, f"the header ends after {size} bytes") from None
    off += len_desc + 2 * (n_chan + 1) * len_name
    if fid == 1:
        off += 4 * n_t
    off += n_t * n_chan * (8 if fid == 3 else 2)
    if size < off:
        raise _corrupt(
            p,
            f"{size} bytes where the header announces {n_chan} channels x {n_t} samples, "
            f"{off} bytes",
        )
    if size > off:
        raise _corrupt(p, f"{size - off} bytes beyond the {off} bytes its header announces")
    if n_t == 0:
        raise _corrupt(p, "the header announces 0 samples")


def _read_outb(p: Path, raw: bytes) -> tuple[pd.DataFrame, str]:
    """The channels of an .outb file as ``FASTOutputFile(p).toDataFrame()`` gives them.

    The layout and arithmetic of ``openfast_io``'s ``load_binary_output``: format 1 (packed
    int16 channels and int32 time, each scaled as (packed - offset) / slope), 2 and 4 (packed
    channels, time t0 + k dt; 4 with the name length in the header), 3 (float64 channels);
    names and units from the fixed-width fields (units without their parentheses).
    """
    _check_outb_layout(p, raw)  # from here on every field lies inside ``raw``
    (fid,) = struct.unpack_from("<h", raw, 0)
    off, len_name = 2, 10
    if fid == 4:
        (len_name,) = struct.unpack_from("<h", raw, off)
        off += 2
    n_chan, n_t = struct.unpack_from("<ii", raw, off)
    t_a, t_b = struct.unpack_from("<dd", raw, off + 8)  # time slope/offset, or t0/step
    off += 24
    if fid != 3:
        slope = np.frombuffer(raw, "<f4", n_chan, off).astype(float)
        offset = np.frombuffer(raw, "<f4", n_chan, off + 4 * n_chan).astype(float)
        off += 8 * n_chan
    (len_desc,) = struct.unpack_from("<i", raw, off)
    off += 4
    desc = raw[off : off + len_desc].decode("latin-1").strip()
    off += len_desc
    fields = [
        raw[off + k * len_name : off + (k + 1) * len_name].decode("latin-1").strip()
        for k in range(2 * (n_chan + 1))
    ]
    off += 2 * (n_chan + 1) * len_name
    names, units = fields[: n_chan + 1], [u[1:-1] for u in fields[n_chan + 1 :]]
    if fid == 1:
        time = (np.frombuffer(raw, "<i4", n_t, off) - t_b) / t_a
        off += 4 * n_t
    else:
        time = t_a + t_b * np.arange(n_t)
    if fid == 3:
        data = np.frombuffer(raw, "<f8", n_t * n_chan, off).reshape(n_t, n_chan)
    else:
        data = (np.frombuffer(raw, "<i2", n_t * n_chan, off).reshape(n_t, n_chan) - offset) / slope
    columns = [f"{n}_[{u.replace('sec', 's')}]" for n, u in zip(names, units, strict=True)]
    return pd.DataFrame(np.column_stack([time, data]), columns=columns), desc


_UNIT_PAREN = re.compile(r"\(([^()]*)\)")
_UNIT_BRACKET = re.compile(r"\[([^\[\]]*)\]")


def _read_out_text(p: Path, raw: bytes) -> tuple[pd.DataFrame, str, str]:
    if b"\x00" in raw:
        raise _corrupt(p, "it contains binary data", "it is not OpenFAST text output")
    try:
        text, encoding = raw.decode("utf-8"), "utf-8"
    except UnicodeDecodeError:
        text, encoding = raw.decode("latin-1"), "latin-1"
    lines = text.splitlines()
    header = None
    for i, line in enumerate(lines[:200]):
        tokens = line.split()
        if tokens and tokens[0].strip("\"'").lower() == "time" and i + 1 < len(lines):
            units = _UNIT_PAREN.findall(lines[i + 1])
            if len(units) != len(tokens):
                units = _UNIT_BRACKET.findall(lines[i + 1])
            if len(units) == len(tokens):
                header = i
                break
    if header is None:
        raise _corrupt(
            p,
            "no channel-name line starting with 'Time' followed by a line of units in "
            "parentheses in its first 200 lines",
            "it is not OpenFAST text output",
        )
    names = [t.strip("\"'") for t in lines[header].split()]
    units = [u.strip().replace("sec", "s") for u in units]
    desc = " ".join(ln.strip().strip('"') for ln in lines[:header] if ln.strip())
    body = [(k, ln) for k, ln in enumerate(lines[header + 2 :], start=header + 3) if ln.strip()]
    if not body:
        raise _corrupt(p, "it has a header but no data rows")
    rows = [ln.split() for _, ln in body]
    n_col = len(names)
    for (lineno, _), row in zip(body, rows, strict=True):
        if len(row) != n_col:
            raise _corrupt(p, f"line {lineno} has {len(row)} values, expected {n_col}")
    try:
        data = np.array(rows, dtype=float)
    except ValueError:
        for (lineno, _), row in zip(body, rows, strict=True):
            for tok in row:
                try:
                    float(tok)
                except ValueError:
                    raise _corrupt(p, f"line {lineno} has the non-numeric value {tok!r}") from None
        raise  # pragma: no cover - np.array failed although every token parses
    columns = [f"{n}_[{u}]" for n, u in zip(names, units, strict=True)]
    return pd.DataFrame(data, columns=columns), desc, encoding


@dataclass(frozen=True)
class _Loaded:
    df: pd.DataFrame
    sha256: str
    reader: str
    description: str


def _load(p: Path) -> _Loaded:
    try:
        raw = p.read_bytes()
    except OSError as e:
        raise DataError(f"could not read OpenFAST file {p}: {e.strerror or e}.") from None
    if not raw:
        raise _corrupt(p, "the file is empty, 0 bytes")
    sha = hashlib.sha256(raw).hexdigest()
    if p.suffix.lower() == ".outb":
        df, desc = _read_outb(p, raw)
        reader = (
            "workbench .outb decoder (the layout and arithmetic of openfast_io's "
            "FAST_output_reader; header checked against size)"
        )
    else:
        df, desc, enc = _read_out_text(p, raw)
        reader = (
            f"workbench text parser ({enc}; openfast_io's text reader fails on non-UTF-8 "
            "headers such as kN·m)"
        )
    return _Loaded(df, sha, reader, desc)


def read_openfast_channels(path: str | Path) -> pd.DataFrame:
    """All channels of an OpenFAST output file, as ``FASTOutputFile.toDataFrame()`` names them.

    Parameters
    ----------
    path : str or path-like
        An OpenFAST ``.out`` (text) or ``.outb`` (binary) file.

    Returns
    -------
    pandas.DataFrame
        One column per file channel named ``Name_[unit]`` (``Time_[s]`` first), values as in the
        file (no unit conversion, no resampling). ``df.attrs`` holds ``file``, ``file_sha256``,
        ``reader`` and ``description`` (the file's header text).

    Raises
    ------
    DataError
        If the file is missing, has another extension, or is empty, truncated or corrupt.

    Notes
    -----
    ``.outb`` files are decoded as ``openfast_io`` decodes them (the same values) once their
    header has been checked against the file size; ``.out`` files are parsed here (UTF-8,
    else latin-1), locating the ``Time`` name line and the unit line beneath it, so headers
    of any length work.
    """
    p = _existing_file(path)
    loaded = _load(p)
    df = loaded.df
    df.attrs.update(
        file=str(p), file_sha256=loaded.sha256, reader=loaded.reader, description=loaded.description
    )
    return df


# --------------------------------------------------------------------------------------------
# time grid and resampling
# --------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Grid:
    t_file: np.ndarray  # nominal (uniform) file times
    t_out: np.ndarray  # exact 40 Hz output grid
    dt_file: float  # nominal file step
    dt_raw: float  # mean step of the file's time column
    snap: float  # largest |file time - nominal time|
    kind: Literal["none", "spline", "poly", "filter"]
    up: int = 1
    down: int = 1

    @property
    def method(self) -> str:
        dt = f"{self.dt_file:.10g} s"
        if self.kind == "none":
            return (
                "none: the file is at 40 Hz; time snapped to the exact grid t0 + k*0.025 s "
                f"(largest correction {self.snap:.3g} s)"
            )
        if self.kind == "spline":
            return (
                f"upsampled from {dt} to 0.025 s by cubic spline interpolation "
                "(scipy.interpolate.CubicSpline, not-a-knot) onto the exact grid t0 + k*0.025 s"
            )
        if self.kind == "poly":
            return (
                f"downsampled from {dt} to 0.025 s by polyphase anti-aliasing resampling "
                f"(scipy.signal.resample_poly, up={self.up}, down={self.down}, Kaiser window "
                "beta=5, padtype='line')"
            )
        return (
            f"downsampled from {dt} to 0.025 s: zero-phase 8th-order Butterworth anti-aliasing "
            "low-pass at 16 Hz (scipy.signal.sosfiltfilt), then cubic spline interpolation "
            "(scipy.interpolate.CubicSpline, not-a-knot)"
        )


def _time_grid(p: Path, t: np.ndarray) -> _Grid:
    n = t.size
    if n < 2:
        raise DataError(f"the file {p} has {n} sample(s); expected a time series.")
    bad = ~np.isfinite(t)
    if bad.any():
        i = int(np.argmax(bad))
        raise DataError(
            f"the file {p} has a non-finite time value at sample {i}; expected finite times."
        )
    d = np.diff(t)
    if not np.all(d > 0):
        i = int(np.argmax(d <= 0))
        raise DataError(
            f"the file {p} has a time vector that is not increasing at t = {t[i + 1]:.6g} s "
            f"(sample {i + 1}, after t = {t[i]:.6g} s); expected strictly increasing time."
        )
    dt_raw = float((t[-1] - t[0]) / (n - 1))
    nominal = float(Fraction(dt_raw).limit_denominator(10_000))
    dt_file = nominal if abs(nominal - dt_raw) <= 1e-6 * dt_raw else dt_raw
    t_file = t[0] + np.arange(n) * dt_file
    snap = float(np.abs(t - t_file).max())
    if snap > 0.01 * dt_file:
        raise DataError(
            f"the file {p} has a non-uniform time step (steps between {d.min():.6g} and "
            f"{d.max():.6g} s, up to {snap:.3g} s off a uniform grid); expected a uniform step."
        )
    k0 = round(float(t[0]) * schema.FS_HZ)
    snapped = abs(float(t[0]) - k0 * schema.DT) <= 1e-6
    ratio = dt_file / schema.DT
    kind: Literal["none", "spline", "poly", "filter"]
    up = down = 1
    if abs(ratio - 1.0) <= 1e-6:
        kind, n_out = "none", n
    else:
        span = float(t_file[-1] - (k0 * schema.DT if snapped else t[0]))
        n_out = int(math.floor(span / schema.DT + 1e-6)) + 1
        if ratio > 1.0:
            kind = "spline"
        else:
            frac = Fraction(ratio).limit_denominator(1000)
            exact = abs(float(frac) - ratio) <= 1e-9 * ratio
            if exact and frac.numerator <= 100:
                kind, up, down = "poly", frac.numerator, frac.denominator
            else:
                kind = "filter"
    j = np.arange(n_out)
    t_out = (k0 + j) / schema.FS_HZ if snapped else float(t[0]) + j * schema.DT
    if kind == "none":  # the output time replaces the file's: report the largest correction
        t_file, snap = t_out, float(np.abs(t - t_out).max())
    return _Grid(t_file, t_out, dt_file, dt_raw, snap, kind, up, down)


def _resample(grid: _Grid, x: np.ndarray) -> np.ndarray:
    """Resample the columns of ``x`` (file samples) onto ``grid.t_out``."""
    if grid.kind == "none":
        return x
    from scipy.signal import butter, resample_poly, sosfiltfilt  # ~0.85 s import: only when used

    t_eval = np.clip(grid.t_out, grid.t_file[0], grid.t_file[-1])
    if grid.kind == "spline":
        return CubicSpline(grid.t_file, x, axis=0, bc_type="not-a-knot")(t_eval)
    if grid.kind == "poly":
        y = resample_poly(x, grid.up, grid.down, axis=0, padtype="line")
        return y[: grid.t_out.size]
    nyq_file = 0.5 / grid.dt_file
    sos = butter(8, 0.8 * 0.5 * schema.FS_HZ / nyq_file, output="sos")
    xf = sosfiltfilt(sos, x, axis=0)
    return CubicSpline(grid.t_file, xf, axis=0, bc_type="not-a-knot")(t_eval)


# --------------------------------------------------------------------------------------------
# derivatives
# --------------------------------------------------------------------------------------------


def _euler_rates(angles_deg: np.ndarray, omega_deg: np.ndarray) -> np.ndarray:
    """Rates of z-y'-x'' Euler angles from the inertial-frame angular velocity.

    With R = Rz(yaw) Ry(pitch) Rx(roll), the inertial angular velocity is
    omega = [roll' cos(pitch) cos(yaw) - pitch' sin(yaw),
             roll' cos(pitch) sin(yaw) + pitch' cos(yaw),
             yaw' - roll' sin(pitch)], inverted here.
    """
    phi, theta, psi = np.deg2rad(angles_deg).T
    wx, wy, wz = omega_deg.T
    cp, sp = np.cos(psi), np.sin(psi)
    a = wx * cp + wy * sp  # = roll' cos(pitch)
    roll_dot = a / np.cos(theta)
    pitch_dot = -wx * sp + wy * cp
    yaw_dot = wz + a * np.tan(theta)
    return np.column_stack([roll_dot, pitch_dot, yaw_dot])


def _agreement(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Correlation and RMS difference relative to std(b); NaN when b is constant."""
    sb = float(np.std(b))
    if sb == 0.0 or float(np.std(a)) == 0.0:
        return math.nan, math.nan
    corr = float(np.corrcoef(a, b)[0, 1])
    return corr, float(np.sqrt(np.mean((a - b) ** 2)) / sb)


# --------------------------------------------------------------------------------------------
# public readers
# --------------------------------------------------------------------------------------------


@dataclass
class _Source:
    column: str
    name: str
    unit: str
    factor: float


def _angular_rates_note(requested: str, euler: bool, sources: Mapping[str, _Source]) -> str:
    if euler:
        return "euler: PtfmRVxi/yi/zi converted exactly to z-y'-x'' Euler-angle rates"
    present = [r for r in _ROTATION_RATES if r in sources]
    if not present:
        return "none: the file has no rotational velocity channels (central differences)"
    if requested == "inertial":
        return "inertial: the file's angular velocity channels used as the Euler-angle rates"
    return (
        "inertial: not all of PtfmRVxi/yi/zi are in the file, so no Euler-rate conversion; "
        "the channels present are used as the Euler-angle rates (first order)"
    )


def _openfast_io_version() -> str:
    try:
        return metadata.version("openfast_io")
    except metadata.PackageNotFoundError:  # pragma: no cover - it is a dependency
        return "unknown"


def _require_channels(p: Path, cmap, index: dict, file_names: list[str]) -> None:
    """One DataError naming every required channel the file lacks (another turbine's set)."""
    missing = []
    for target in _TARGETS:
        if not (target in _REQUIRED or target in cmap.overridden):
            continue
        tried = cmap.candidates(target)
        if any(n.lower() in index for n in tried):
            continue
        hint = next((h for h in (close_matches(n, file_names) for n in tried) if h), "")
        missing.append(f"no channel for {target!r} (tried {', '.join(tried)}){hint}")
    if not missing:
        return
    raise DataError(
        f"the file {p} lacks {len(missing)} required channel(s): {'; '.join(missing)}; "
        "name the file's channels with a channel_map entry (target: file channel) or add "
        "them to the OpenFAST output list."
    )


def read_openfast(
    path: str | Path,
    *,
    channel_map: Mapping[str, str | Sequence[str]] | ChannelMap | None = None,
    dlc: str | None = None,
    angular_rates: AngularRates = "euler",
) -> xr.Dataset:
    """Read an OpenFAST output file into a record of the workbench schema.

    Parameters
    ----------
    path : str or path-like
        An OpenFAST ``.out`` (text) or ``.outb`` (binary) output file.
    channel_map : mapping or ChannelMap, optional
        ``target -> file channel`` (or a list of names tried in order) overriding the default
        aliases of :data:`DEFAULT_ALIASES` for those targets; see :class:`ChannelMap`.
    dlc : str, optional
        The load case the file simulates (``"DLC1"`` ... ``"DLC8"``), validated with
        :func:`workbench.data.cases.get_case` and recorded.
    angular_rates : {"euler", "inertial"}
        How the file's rotational velocity channels become the derivative states of roll,
        pitch and yaw: ``"euler"`` (default) converts the inertial angular velocity exactly to
        the rates of the z-y'-x'' (yaw-pitch-roll) Euler angles OpenFAST reports;
        ``"inertial"`` uses ``PtfmRVxi/yi/zi`` as they are (equal to the Euler-angle rates to
        first order in the angles).

    Returns
    -------
    xarray.Dataset
        A record of :func:`workbench.data.schema.make_record`: the 16 states and 2 inputs in
        canonical units on the exact grid t0 + k * 0.025 s, and the auxiliary channels the file
        has. Dataset attributes: ``source="openfast"``, ``file`` (absolute path),
        ``file_sha256``, ``file_dt`` (the file's nominal step) and ``file_dt_raw`` (the mean
        step of its time column), ``resampled`` (0/1) and ``resample_method``,
        ``resample_period`` (samples after which the resampler's pattern repeats: ``up`` of a
        polyphase resampling, else 1; the stuck-sensor check of :mod:`workbench.data.checks`
        compares samples that far apart), ``generator``,
        ``reader``, ``file_description``, ``t_file_start``, ``t_file_end``, ``angular_rates``,
        ``channel_sources`` (JSON: target -> file channel), ``dlc`` and ``dlc_description``
        if given, ``wind_note`` if the hub wind is the rotor-relative ``RtVAvgxh``, and
        ``skipped_channels`` (JSON) if an auxiliary channel was unusable. Every variable has
        ``file_channel`` and ``file_units``; every derivative has ``derivative_method``.

    Raises
    ------
    DataError
        For a missing, empty, truncated or corrupt file; a required channel absent (the message
        lists the names tried and close matches) or in an unknown unit; a non-finite value in
        a state or input channel (naming channel and time); a time vector that is not
        increasing or not uniform.
    ConfigError
        For a bad ``channel_map`` entry or ``angular_rates`` value.

    Notes
    -----
    *Units.* The unit is parsed from each column name (``_[deg]``, ``_(deg)``) and converted
    to the schema's: rad -> deg, rad/s -> deg/s for rotation rates, rad/s or deg/s -> rpm for
    the rotor speed, W -> kW, N -> kN, any spelling of kN m (``kN-m``, ``kN·m``, ``kNm``).

    *Resampling.* File times are taken as the nominal uniform grid t0 + k * dt (the step
    recovered as a simple fraction, so the float32 step 0.10000000149 of FAST v7 files is
    0.1 s). A 40 Hz file whose time column only carries float noise is not resampled, its
    time is snapped to t0 + k * 0.025 s. A coarser file is upsampled by a not-a-knot cubic
    spline (exact at the file's samples); a finer one is downsampled with the polyphase
    anti-aliasing filter of ``scipy.signal.resample_poly`` when dt / 0.025 is a simple
    fraction, else by a zero-phase Butterworth low-pass at 16 Hz and the cubic spline.
    t0 is snapped to a multiple of 0.025 s when within 1 us of one.

    *Stuck sensors.* Reading does not judge the signals: a channel frozen at one value is read
    as it is. An estimation refuses it over the stretch it uses
    (:func:`workbench.data.checks.check_frozen`); polyphase resampling with ``up > 1`` turns a
    frozen stretch into a pattern of period ``up``, which ``resample_period`` records.

    *Derivatives.* Translational rates come from ``PtfmTVxi/yi/zi`` (m/s, inertial frame,
    the exact derivatives of surge, sway and heave). ``PtfmRVxi/yi/zi`` (deg/s) are the
    platform's angular velocity in the inertial frame, equal to the Euler-angle rates
    roll', pitch', yaw' only to first order in the angles. The neglected terms are products
    like yaw * pitch' and pitch * roll', which are not small against the tiny roll and yaw
    rates of a head-sea case (in the shared IEA-15 DLC1 run the raw PtfmRVxi and PtfmRVzi
    differ from the derivatives of PtfmRoll and PtfmYaw by 85 % and 66 % RMS), so by default
    they are converted exactly to z-y'-x'' Euler-angle rates:
    pitch' = -wx sin(yaw) + wy cos(yaw), roll' = (wx cos(yaw) + wy sin(yaw)) / cos(pitch),
    yaw' = wz + (wx cos(yaw) + wy sin(yaw)) tan(pitch). This is the convention of the
    large-rotation ElastoDyn of OpenFAST 4 and later, verified on the shared OpenFAST v5 runs
    (the converted rates agree with the central differences of the angles to a correlation of
    0.9998 or better; for older small-rotation files the two choices differ only to second
    order). Channels missing from the file are
    differentiated: second-order central differences ``numpy.gradient(x, 0.025,
    edge_order=2)`` of the clean 40 Hz signal, after resampling (``TTDspFA_dot`` and
    ``RotSpeed_dot`` always are, OpenFAST has no such outputs). Each derivative records its
    origin in ``derivative_method``; one taken from the file also records its agreement with
    the central difference (``check_corr_central_difference``,
    ``check_rel_rms_central_difference``).

    *Wind.* ``Wind1VelX`` falls back to ``WindVxi`` and, last, to ``RtVAvgxh``, the
    rotor-averaged wind relative to the moving rotor, which is not the free wind; that
    fallback is recorded in ``wind_note``.
    """
    if angular_rates not in ("euler", "inertial"):
        raise ConfigError(f"angular_rates must be 'euler' or 'inertial', got {angular_rates!r}.")
    cmap = ChannelMap.from_overrides(channel_map)
    case = get_case(dlc) if dlc is not None else None
    p = _existing_file(path)
    loaded = _load(p)
    df = loaded.df
    columns = [str(c) for c in df.columns]
    parsed = [split_channel(c) for c in columns]
    index: dict[str, int] = {}
    for j, (name, _) in enumerate(parsed):
        index.setdefault(name.lower(), j)
    file_names = [name for name, _ in parsed]

    # --- time ---------------------------------------------------------------------------------
    if "time" not in index:
        raise DataError(
            f"the file {p} has no Time channel{close_matches('Time', file_names)}; expected "
            "OpenFAST output with time in the first column."
        )
    jt = index["time"]
    t_unit = parsed[jt][1]
    if _normalize_unit(t_unit) not in ("s", ""):
        raise DataError(f"the file {p} gives time in {t_unit!r}; expected seconds (s).")
    t = df.iloc[:, jt].to_numpy(dtype=float)
    grid = _time_grid(p, t)

    # --- select and convert channels ----------------------------------------------------------
    sources: dict[str, _Source] = {}
    values: dict[str, np.ndarray] = {}
    skipped: dict[str, str] = {}
    _require_channels(p, cmap, index, file_names)
    for target in _TARGETS:
        tried = cmap.candidates(target)
        hit = next((index[n.lower()] for n in tried if n.lower() in index), None)
        must = target in _REQUIRED or target in cmap.overridden
        if hit is None:
            continue
        name, unit = parsed[hit]
        target_unit = schema.units(target)
        info, want = _unit_info(unit), _unit_info(target_unit)
        if info is None or want is None or info[0] != want[0]:
            why = "an unknown unit" if info is None else f"a unit of {info[0]}"
            if must or target in _DERIVATIVES:
                raise DataError(
                    f"the file {p} gives {target!r} in channel {columns[hit]!r} with {why} "
                    f"({unit!r}); expected a unit convertible to {target_unit!r}."
                )
            skipped[target] = f"{columns[hit]}: {why} ({unit!r}), expected {target_unit!r}"
            continue
        x = df.iloc[:, hit].to_numpy(dtype=float) * (info[1] / want[1])
        bad = ~np.isfinite(x)
        if bad.any():
            if target in schema.AUXILIARY and target not in cmap.overridden:
                skipped[target] = f"{columns[hit]}: {int(bad.sum())} non-finite value(s)"
                continue
            i = int(np.argmax(bad))
            raise DataError(
                f"the file {p} has {int(bad.sum())} non-finite value(s) in channel "
                f"{columns[hit]!r} (for {target!r}), the first at t = {t[i]:.3f} s; expected "
                "finite numbers."
            )
        sources[target] = _Source(columns[hit], name, unit, info[1] / want[1])
        values[target] = x

    # --- rotation rates: inertial angular velocity -> Euler-angle rates -----------------------
    euler = angular_rates == "euler" and all(r in values for r in _ROTATION_RATES)
    if euler:
        rates = _euler_rates(
            np.column_stack([values[a] for a in _ROTATIONS]),
            np.column_stack([values[r] for r in _ROTATION_RATES]),
        )
        for k, r in enumerate(_ROTATION_RATES):
            values[r] = rates[:, k]

    # --- resample everything onto the 40 Hz grid ----------------------------------------------
    names = list(values)
    stacked = _resample(grid, np.column_stack([values[n] for n in names]))
    out = {n: stacked[:, k] for k, n in enumerate(names)}

    # --- derivatives --------------------------------------------------------------------------
    channel_attrs: dict[str, dict[str, object]] = {}
    channel_sources: dict[str, str] = {}
    for target, src in sources.items():
        a: dict[str, object] = {"file_channel": src.column, "file_units": src.unit}
        if src.factor != 1.0:
            a["unit_conversion"] = f"{src.unit} -> {schema.units(target)}, x {src.factor:.12g}"
        channel_attrs[target] = a
        channel_sources[target] = src.name
    rv_names = ", ".join(sources[r].name for r in _ROTATION_RATES if r in sources)
    for disp in schema.DISPLACEMENTS:
        target = f"{disp}_dot"
        cd = np.gradient(out[disp], schema.DT, edge_order=2)
        if target not in sources:
            out[target] = cd
            channel_attrs[target] = {
                "derivative_method": _CENTRAL_DIFFERENCE.format(name=disp),
                "file_channel": sources[disp].column,
                "file_units": sources[disp].unit,
            }
            channel_sources[target] = f"d/dt {sources[disp].name}"
            continue
        src = sources[target]
        if target in _ROTATION_RATES and euler:
            method = (
                f"file channels {rv_names} (inertial angular velocity) converted exactly to the "
                f"rate of the z-y'-x'' (yaw-pitch-roll) Euler angle {disp}"
            )
            channel_sources[target] = f"{src.name} (Euler-rate conversion of {rv_names})"
        elif target in _ROTATION_RATES:
            method = (
                f"file channel {src.name} (inertial angular velocity, equal to the rate of "
                f"{disp} to first order in the angles)"
            )
        else:
            method = f"file channel {src.name}"
        corr, rel = _agreement(out[target], cd)
        channel_attrs[target].update(
            derivative_method=method,
            check_corr_central_difference=corr,
            check_rel_rms_central_difference=rel,
        )

    # --- attributes and record ----------------------------------------------------------------
    attrs: dict[str, object] = {
        "source": "openfast",
        "file": str(p),
        "file_sha256": loaded.sha256,
        "file_dt": grid.dt_file,
        "file_dt_raw": grid.dt_raw,
        "resampled": int(grid.kind != "none"),
        "resample_method": grid.method,
        "resample_period": grid.up if grid.kind == "poly" else 1,
        "generator": f"openfast-io {_openfast_io_version()}",
        "reader": loaded.reader,
        "file_description": loaded.description,
        "t_file_start": float(t[0]),
        "t_file_end": float(t[-1]),
        "n_file_samples": int(t.size),
        "angular_rates": _angular_rates_note(angular_rates, euler, sources),
        "channel_sources": json.dumps(channel_sources),
    }
    if case is not None:
        attrs["dlc"] = case.dlc
        attrs["dlc_description"] = case.description
    if sources["Wind1VelX"].name.lower() == _ROTOR_RELATIVE_WIND:
        note = (
            f"Wind1VelX is the file's {sources['Wind1VelX'].name}, the rotor-averaged wind "
            "relative to the moving rotor, not the free hub-height wind (no Wind1VelX or "
            "WindVxi channel)"
        )
        attrs["wind_note"] = note
        channel_attrs["Wind1VelX"]["note"] = note
    if skipped:
        attrs["skipped_channels"] = json.dumps(skipped)
    ordered = [n for n in schema.STATES + schema.INPUTS + tuple(schema.AUXILIARY) if n in out]
    return schema.make_record(
        grid.t_out,
        {n: out[n] for n in ordered},
        attrs,
        {n: channel_attrs[n] for n in ordered},
    )


def openfast_folder_record(
    directory: str | Path,
    dlc: str,
    *,
    pattern: str = "{dlc}.outb",
    channel_map: Mapping[str, str | Sequence[str]] | ChannelMap | None = None,
    angular_rates: AngularRates = "euler",
) -> xr.Dataset:
    """The record of one DLC from a folder of per-DLC OpenFAST files.

    Parameters
    ----------
    directory : str or path-like
        Folder holding one output file per load case, e.g. ``DLC1.outb``, ``DLC2.outb``.
    dlc : str
        Load case of the matrix (``"DLC1"`` ... ``"DLC8"``, case-insensitive).
    pattern : str
        File name relative to ``directory`` with a ``{dlc}`` placeholder (the canonical
        name, e.g. ``DLC2``). Without a ``.out``/``.outb`` extension, ``.outb`` is tried, then
        ``.out``.
    channel_map : mapping or ChannelMap, optional
        As in :func:`read_openfast`.
    angular_rates : {"euler", "inertial"}
        As in :func:`read_openfast`.

    Returns
    -------
    xarray.Dataset
        The record of :func:`read_openfast`, with ``dlc`` and ``dlc_description`` set.

    Raises
    ------
    DataError
        For an unknown DLC, a missing folder, or no file for the DLC (the message lists the
        OpenFAST files the folder has); and everything :func:`read_openfast` raises.
    ConfigError
        For a pattern without a ``{dlc}`` placeholder or with other placeholders.

    Notes
    -----
    When the exact name is absent, a file whose name differs only in case is accepted.
    """
    case = get_case(dlc)
    if "{dlc}" not in pattern:
        raise ConfigError(
            f"pattern {pattern!r} has no {{dlc}} placeholder; expected e.g. '{{dlc}}.outb'."
        )
    try:
        name = pattern.format(dlc=case.dlc)
    except (KeyError, IndexError, ValueError):
        raise ConfigError(
            f"pattern {pattern!r} must contain {{dlc}} and no other placeholders."
        ) from None
    folder = Path(directory).expanduser().resolve()
    if not folder.is_dir():
        raise DataError(
            f"the OpenFAST folder {folder} does not exist; expected a folder with one file per "
            f"DLC named like {pattern!r}."
        )
    has_ext = Path(name).suffix.lower() in (".out", ".outb")
    wanted = [name] if has_ext else [f"{name}.outb", f"{name}.out"]
    for w in wanted:
        cand = folder / w
        if cand.is_file():
            return read_openfast(
                cand, channel_map=channel_map, dlc=case.dlc, angular_rates=angular_rates
            )
    for w in wanted:
        target = folder / w
        if target.parent.is_dir():
            for f in sorted(target.parent.iterdir()):
                if f.name.lower() == target.name.lower() and f.is_file():
                    return read_openfast(
                        f, channel_map=channel_map, dlc=case.dlc, angular_rates=angular_rates
                    )
    present = sorted(
        f.name for f in folder.iterdir() if f.is_file() and f.suffix.lower() in (".out", ".outb")
    )
    listing = ", ".join(present[:20]) + (", ..." if len(present) > 20 else "")
    raise DataError(
        f"the folder {folder} has no file for {case.dlc} (looked for {', '.join(wanted)}); "
        f"expected one of its OpenFAST files, which are: {listing or 'none (.out/.outb)'}."
    )
