"""Reading the channel table of an OpenFAST output file (``.out`` text, ``.outb`` binary).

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
"""

from __future__ import annotations

import hashlib
import re
import struct
from dataclasses import dataclass
from importlib import metadata
from pathlib import Path

import numpy as np
import pandas as pd

from workbench.errors import DataError


def _corrupt(path: Path, why: str, what: str = "it looks truncated or corrupt") -> DataError:
    return DataError(f"could not read OpenFAST file {path}: {what} ({why}).")


def existing_file(path: str | Path) -> Path:
    """The absolute path of an existing OpenFAST output file.

    Parameters
    ----------
    path : str or path-like
        A ``.out`` or ``.outb`` file (``~`` expanded).

    Returns
    -------
    Path
        The resolved path.

    Raises
    ------
    DataError
        If the path does not exist, is not a file or has another extension.
    """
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
class LoadedFile:
    """The channel table of an OpenFAST file and how it was read.

    Parameters
    ----------
    df : pandas.DataFrame
        One column per file channel, named ``Name_[unit]`` (``Time_[s]`` first), values as in
        the file.
    sha256 : str
        SHA-256 of the file's bytes.
    reader : str
        Which parser read it.
    description : str
        The file's header text.
    """

    df: pd.DataFrame
    sha256: str
    reader: str
    description: str


def load_file(p: Path) -> LoadedFile:
    """Read and parse an OpenFAST output file (binary by ``.outb``, else text).

    Parameters
    ----------
    p : Path
        An existing file (:func:`existing_file`).

    Returns
    -------
    LoadedFile

    Raises
    ------
    DataError
        If the file cannot be read, is empty, truncated or corrupt.
    """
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
    return LoadedFile(df, sha, reader, desc)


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
    p = existing_file(path)
    loaded = load_file(p)
    df = loaded.df
    df.attrs.update(
        file=str(p), file_sha256=loaded.sha256, reader=loaded.reader, description=loaded.description
    )
    return df


def openfast_io_version() -> str:
    """The installed ``openfast_io`` version (the reader the decoders follow), or "unknown"."""
    try:
        return metadata.version("openfast_io")
    except metadata.PackageNotFoundError:  # pragma: no cover - it is a dependency
        return "unknown"
