"""Assembling a workbench record from an OpenFAST output file, and the record of a DLC folder.

:func:`read_openfast` composes the phases of reading one file: the time grid
(:mod:`~workbench.data.openfast.resample`), the selection and unit conversion of the file
channels (:mod:`~workbench.data.openfast.channels`, :mod:`~workbench.data.openfast.units`),
the conversion of the inertial angular velocity to Euler-angle rates, resampling onto the
exact 40 Hz grid, the derivative states, and the attributes of the record.
:func:`openfast_folder_record` finds a DLC's file in a folder of per-DLC files.
"""

from __future__ import annotations

import json
import math
import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np
import xarray as xr

from workbench.data import schema
from workbench.data.cases import LoadCase, get_case
from workbench.data.openfast.channels import (
    DERIVATIVES,
    REQUIRED,
    ROTATION_RATES,
    ROTATIONS,
    ROTOR_RELATIVE_WIND,
    TARGETS,
    ChannelMap,
    require_channels,
    split_channel,
)
from workbench.data.openfast.readers import (
    LoadedFile,
    existing_file,
    load_file,
    openfast_io_version,
)
from workbench.data.openfast.resample import TimeGrid, resample, time_grid
from workbench.data.openfast.units import normalize_unit, unit_info
from workbench.errors import ConfigError, DataError, close_matches

AngularRates = Literal["euler", "inertial"]

_CENTRAL_DIFFERENCE = "central difference (numpy.gradient, edge_order=2) of {name} at 40 Hz"


@dataclass(frozen=True)
class _Table:
    """A file's channel table with its columns split into name and unit."""

    path: Path
    loaded: LoadedFile
    columns: list[str]
    parsed: list[tuple[str, str]]
    index: dict[str, int]  # lower-case channel name -> first column of that name
    names: list[str]

    def column(self, j: int) -> np.ndarray:
        return self.loaded.df.iloc[:, j].to_numpy(dtype=float)


@dataclass
class _Source:
    column: str
    name: str
    unit: str
    factor: float


@dataclass
class _Selected:
    """The file channels chosen for the targets, in canonical units at the file's samples."""

    sources: dict[str, _Source]
    values: dict[str, np.ndarray]
    skipped: dict[str, str]


def _open_table(path: str | Path) -> _Table:
    p = existing_file(path)
    loaded = load_file(p)
    columns = [str(c) for c in loaded.df.columns]
    parsed = [split_channel(c) for c in columns]
    index: dict[str, int] = {}
    for j, (name, _) in enumerate(parsed):
        index.setdefault(name.lower(), j)
    return _Table(p, loaded, columns, parsed, index, [name for name, _ in parsed])


def _file_time(table: _Table) -> tuple[np.ndarray, TimeGrid]:
    """The file's time column (seconds) and its grid."""
    p = table.path
    if "time" not in table.index:
        raise DataError(
            f"the file {p} has no Time channel{close_matches('Time', table.names)}; expected "
            "OpenFAST output with time in the first column."
        )
    jt = table.index["time"]
    t_unit = table.parsed[jt][1]
    if normalize_unit(t_unit) not in ("s", ""):
        raise DataError(f"the file {p} gives time in {t_unit!r}; expected seconds (s).")
    t = table.column(jt)
    return t, time_grid(p, t)


def _select_channels(table: _Table, cmap: ChannelMap, t: np.ndarray) -> _Selected:
    """Pick each target's file channel and convert it to the schema's unit.

    An auxiliary channel in an unconvertible unit or with non-finite values is skipped (and
    recorded); a required, user-named or derivative one is an error.
    """
    p, columns = table.path, table.columns
    sel = _Selected({}, {}, {})
    require_channels(p, cmap, table.index, table.names)
    for target in TARGETS:
        tried = cmap.candidates(target)
        hit = next((table.index[n.lower()] for n in tried if n.lower() in table.index), None)
        must = target in REQUIRED or target in cmap.overridden
        if hit is None:
            continue
        name, unit = table.parsed[hit]
        target_unit = schema.units(target)
        info, want = unit_info(unit), unit_info(target_unit)
        if info is None or want is None or info[0] != want[0]:
            why = "an unknown unit" if info is None else f"a unit of {info[0]}"
            if must or target in DERIVATIVES:
                raise DataError(
                    f"the file {p} gives {target!r} in channel {columns[hit]!r} with {why} "
                    f"({unit!r}); expected a unit convertible to {target_unit!r}."
                )
            sel.skipped[target] = f"{columns[hit]}: {why} ({unit!r}), expected {target_unit!r}"
            continue
        x = table.column(hit) * (info[1] / want[1])
        bad = ~np.isfinite(x)
        if bad.any():
            if target in schema.AUXILIARY and target not in cmap.overridden:
                sel.skipped[target] = f"{columns[hit]}: {int(bad.sum())} non-finite value(s)"
                continue
            i = int(np.argmax(bad))
            raise DataError(
                f"the file {p} has {int(bad.sum())} non-finite value(s) in channel "
                f"{columns[hit]!r} (for {target!r}), the first at t = {t[i]:.3f} s; expected "
                "finite numbers."
            )
        sel.sources[target] = _Source(columns[hit], name, unit, info[1] / want[1])
        sel.values[target] = x
    return sel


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


def _convert_rotation_rates(values: dict[str, np.ndarray], angular_rates: AngularRates) -> bool:
    """Convert the inertial angular velocity to Euler-angle rates in ``values``, in place.

    Done when ``angular_rates`` is "euler" and all three rate channels are there; returns
    whether it was done.
    """
    euler = angular_rates == "euler" and all(r in values for r in ROTATION_RATES)
    if euler:
        rates = _euler_rates(
            np.column_stack([values[a] for a in ROTATIONS]),
            np.column_stack([values[r] for r in ROTATION_RATES]),
        )
        for k, r in enumerate(ROTATION_RATES):
            values[r] = rates[:, k]
    return euler


def _on_grid(grid: TimeGrid, values: Mapping[str, np.ndarray]) -> dict[str, np.ndarray]:
    """Every channel resampled onto the 40 Hz grid (one call for all columns)."""
    names = list(values)
    stacked = resample(grid, np.column_stack([values[n] for n in names]))
    return {n: stacked[:, k] for k, n in enumerate(names)}


def _agreement(a: np.ndarray, b: np.ndarray) -> tuple[float, float]:
    """Correlation and RMS difference relative to std(b); NaN when b is constant."""
    sb = float(np.std(b))
    if sb == 0.0 or float(np.std(a)) == 0.0:
        return math.nan, math.nan
    corr = float(np.corrcoef(a, b)[0, 1])
    return corr, float(np.sqrt(np.mean((a - b) ** 2)) / sb)


def _derivatives(
    out: dict[str, np.ndarray], sources: Mapping[str, _Source], euler: bool
) -> tuple[dict[str, dict[str, object]], dict[str, str]]:
    """Add the missing derivative states to ``out`` (central differences at 40 Hz).

    Returns the variable attributes (file channel, units, conversion, derivative method and
    agreement with the central difference) and the target -> file channel map.
    """
    channel_attrs: dict[str, dict[str, object]] = {}
    channel_sources: dict[str, str] = {}
    for target, src in sources.items():
        a: dict[str, object] = {"file_channel": src.column, "file_units": src.unit}
        if src.factor != 1.0:
            a["unit_conversion"] = f"{src.unit} -> {schema.units(target)}, x {src.factor:.12g}"
        channel_attrs[target] = a
        channel_sources[target] = src.name
    rv_names = ", ".join(sources[r].name for r in ROTATION_RATES if r in sources)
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
        if target in ROTATION_RATES and euler:
            method = (
                f"file channels {rv_names} (inertial angular velocity) converted exactly to the "
                f"rate of the z-y'-x'' (yaw-pitch-roll) Euler angle {disp}"
            )
            channel_sources[target] = f"{src.name} (Euler-rate conversion of {rv_names})"
        elif target in ROTATION_RATES:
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
    return channel_attrs, channel_sources


def _angular_rates_note(requested: str, euler: bool, sources: Mapping[str, _Source]) -> str:
    if euler:
        return "euler: PtfmRVxi/yi/zi converted exactly to z-y'-x'' Euler-angle rates"
    present = [r for r in ROTATION_RATES if r in sources]
    if not present:
        return "none: the file has no rotational velocity channels (central differences)"
    if requested == "inertial":
        return "inertial: the file's angular velocity channels used as the Euler-angle rates"
    return (
        "inertial: not all of PtfmRVxi/yi/zi are in the file, so no Euler-rate conversion; "
        "the channels present are used as the Euler-angle rates (first order)"
    )


def _record_attrs(
    table: _Table,
    t: np.ndarray,
    grid: TimeGrid,
    note: str,
    channel_sources: Mapping[str, str],
    case: LoadCase | None,
) -> dict[str, object]:
    """The record's provenance attributes (before the wind note and skipped channels)."""
    loaded = table.loaded
    attrs: dict[str, object] = {
        "source": "openfast",
        "file": str(table.path),
        "file_sha256": loaded.sha256,
        "file_dt": grid.dt_file,
        "file_dt_raw": grid.dt_raw,
        "resampled": int(grid.kind != "none"),
        "resample_method": grid.method,
        "resample_period": grid.up if grid.kind == "poly" else 1,
        "generator": file_generator(loaded.description),
        "reader": loaded.reader,
        "openfast_io_version": openfast_io_version(),
        "file_description": loaded.description,
        "t_file_start": float(t[0]),
        "t_file_end": float(t[-1]),
        "n_file_samples": int(t.size),
        "angular_rates": note,
        "channel_sources": json.dumps(channel_sources),
    }
    if case is not None:
        attrs["dlc"] = case.dlc
        attrs["dlc_description"] = case.description
    return attrs


_GENERATOR = re.compile(r"\b(?:using|by) ((?:Open)?FAST(?:\.Farm)?\b(?: \([^)]*\))?)")
_COMMIT = re.compile(r"\bat commit (\S+?)[.,;]?(?:\s|$)")


def file_generator(description: str) -> str:
    """The program that wrote an OpenFAST output file, as its header names it.

    Parameters
    ----------
    description : str
        The file's header text (``Predictions were generated on ... using OpenFAST, compiled
        ... at commit v1.0 ...`` or ``These predictions were generated by FAST (v7.02.00a-bjj,
        28-Aug-2012) ...``).

    Returns
    -------
    str
        ``"OpenFAST"`` (with ``commit ...`` when the header gives a real one), ``"FAST (v...)"``,
        or a sentence saying the header does not name the program.
    """
    found = _GENERATOR.search(description)
    if found is None:
        return "OpenFAST or FAST (the file header does not name the program)"
    name = found.group(1)
    commit = _COMMIT.search(description)
    if commit is not None and "NOTFOUND" not in commit.group(1).upper():
        name += f" (commit {commit.group(1)})"
    return name


def _wind_note(wind: _Source) -> str | None:
    """The note on a hub wind that is the rotor-relative ``RtVAvgxh``, else None."""
    if wind.name.lower() != ROTOR_RELATIVE_WIND:
        return None
    return (
        f"Wind1VelX is the file's {wind.name}, the rotor-averaged wind "
        "relative to the moving rotor, not the free hub-height wind (no Wind1VelX or "
        "WindVxi channel)"
    )


# Long only by its docstring (the reading conventions, ~100 lines); the body is ~25 lines.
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
        compares samples that far apart), ``generator`` (the program that wrote the file, from
        its header: :func:`file_generator`), ``reader``, ``openfast_io_version`` (the
        ``openfast_io`` whose layout the readers follow), ``file_description``,
        ``t_file_start``, ``t_file_end``, ``angular_rates``,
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
    table = _open_table(path)
    t, grid = _file_time(table)
    sel = _select_channels(table, cmap, t)
    euler = _convert_rotation_rates(sel.values, angular_rates)
    out = _on_grid(grid, sel.values)
    channel_attrs, channel_sources = _derivatives(out, sel.sources, euler)
    note = _angular_rates_note(angular_rates, euler, sel.sources)
    attrs = _record_attrs(table, t, grid, note, channel_sources, case)
    wind = _wind_note(sel.sources["Wind1VelX"])
    if wind is not None:
        attrs["wind_note"] = wind
        channel_attrs["Wind1VelX"]["note"] = wind
    if sel.skipped:
        attrs["skipped_channels"] = json.dumps(sel.skipped)
    ordered = [n for n in TARGETS if n in out]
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
    folder = Path(directory).expanduser().resolve()
    if not folder.is_dir():
        raise DataError(
            f"the OpenFAST folder {folder} does not exist; expected a folder with one file per "
            f"DLC named like {pattern!r}."
        )
    wanted = _wanted_names(pattern, case)
    found = _find_file(folder, wanted)
    if found is not None:
        return read_openfast(
            found, channel_map=channel_map, dlc=case.dlc, angular_rates=angular_rates
        )
    present = sorted(
        f.name for f in folder.iterdir() if f.is_file() and f.suffix.lower() in (".out", ".outb")
    )
    listing = ", ".join(present[:20]) + (", ..." if len(present) > 20 else "")
    raise DataError(
        f"the folder {folder} has no file for {case.dlc} (looked for {', '.join(wanted)}); "
        f"expected one of its OpenFAST files, which are: {listing or 'none (.out/.outb)'}."
    )


def dlc_file(directory: str | Path, pattern: str, dlc: str) -> Path | None:
    """The file of a DLC in a folder of per-DLC files, as :func:`openfast_folder_record` finds it.

    Parameters
    ----------
    directory : str or path-like
        The folder.
    pattern : str
        File name relative to it with ``{dlc}`` (as in :func:`openfast_folder_record`).
    dlc : str
        Load case of the matrix.

    Returns
    -------
    Path or None
        None where the folder has no such file.
    """
    return _find_file(Path(directory).expanduser(), _wanted_names(pattern, get_case(dlc)))


def _wanted_names(pattern: str, case: LoadCase) -> list[str]:
    """The file names tried for a DLC: the pattern's, or with ``.outb`` then ``.out``."""
    name = _dlc_file_name(pattern, case)
    has_ext = Path(name).suffix.lower() in (".out", ".outb")
    return [name] if has_ext else [f"{name}.outb", f"{name}.out"]


def _dlc_file_name(pattern: str, case: LoadCase) -> str:
    """The pattern with the DLC's canonical name for ``{dlc}`` (ConfigError for a bad one)."""
    if "{dlc}" not in pattern:
        raise ConfigError(
            f"pattern {pattern!r} has no {{dlc}} placeholder; expected e.g. '{{dlc}}.outb'."
        )
    try:
        return pattern.format(dlc=case.dlc)
    except (KeyError, IndexError, ValueError):
        raise ConfigError(
            f"pattern {pattern!r} must contain {{dlc}} and no other placeholders."
        ) from None


def _find_file(folder: Path, wanted: Sequence[str]) -> Path | None:
    """The first of the wanted names that is a file, else one differing only in case."""
    for w in wanted:
        cand = folder / w
        if cand.is_file():
            return cand
    for w in wanted:
        target = folder / w
        if target.parent.is_dir():
            for f in sorted(target.parent.iterdir()):
                if f.name.lower() == target.name.lower() and f.is_file():
                    return f
    return None
