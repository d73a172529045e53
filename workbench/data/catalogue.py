"""Your own OpenFAST runs as samples: a case file, or one sample per file with no configuration.

A folder of OpenFAST output files (``.out`` or ``.outb``, any names, any length, any output
step: records are resampled to 40 Hz) becomes a :class:`~workbench.data.cases.Catalogue`:

* **with a case file** (``cases.yaml``, ``cases.yml`` or ``cases.csv`` in the folder, or any
  path given as ``data.cases``): one sample per entry, ``file``, ``t0``, ``t1`` (s, in the
  file's time), ``label`` (the sample id), and optionally ``group`` (default: the file's stem),
  ``description``, ``wave``, ``hs``, ``tp``, ``wind``, ``wind_mean`` (recorded, not used by
  the estimator). YAML is a list of such mappings (or ``{samples: [...]}``); CSV has one header
  row with these names.
* **zero-config** (no case file): every ``.out``/``.outb`` of the folder is one sample, its
  label and group the file's stem, its segment the last ``segment_s`` = 40 s of the record.
  The first ``warmup_s`` = 60 s of a record are OpenFAST's start-up transient and never part
  of a segment; a record must therefore be at least warm-up + segment long. The history the
  estimator reads before a segment (20 s by default) may reach into the warm-up.

A folder whose OpenFAST files are all named like the paper's load cases (``DLC1`` ...
``DLC8``), or are the files ``data.pattern`` names for them (``run_{dlc}.outb``,
``{dlc}/run.outb``), and that has no case file is the paper's matrix (its fixed 1385–1725 s
windows).
Every problem is one :class:`~workbench.errors.DataError` sentence naming the entry and the fix.
"""

from __future__ import annotations

import csv
import math
import re
from pathlib import Path

from workbench.data.cases import Catalogue, RunCase, Sample, dlc_names_paper
from workbench.data.schema import DT
from workbench.errors import ConfigError, DataError, close_matches

#: OpenFAST's start-up transient, excluded from zero-config segments (s)
WARMUP_S = 60.0
#: length of a zero-config segment (s), the paper's 40 s
SEGMENT_S = 40.0
#: case file names looked for in the folder, in this order
CASE_FILES = ("cases.yaml", "cases.yml", "cases.csv")
REQUIRED = ("file", "t0", "t1", "label")
OPTIONAL = ("group", "description", "wave", "hs", "tp", "wind", "wind_mean")
_LABEL = re.compile(r"^[A-Za-z0-9_.\-]+$")
_RESERVED = re.compile(r"^(S\d+|DLC\d+|all|segments:.*)$", re.IGNORECASE)


def openfast_files(directory: Path) -> list[Path]:
    """The OpenFAST output files of a folder, sorted by name."""
    return sorted(
        p for p in directory.iterdir() if p.is_file() and p.suffix.lower() in (".out", ".outb")
    )


def is_paper_folder(directory: Path, pattern: str = "{dlc}.outb") -> bool:
    """Whether a folder holds the paper's matrix: files of its DLCs and no other OpenFAST file.

    Parameters
    ----------
    directory : Path
        The folder.
    pattern : str
        ``data.pattern``: the file of a DLC relative to the folder with ``{dlc}`` (e.g.
        ``run_{dlc}.outb`` or ``{dlc}/run.outb``); one without ``{dlc}`` names no DLC.

    Returns
    -------
    bool
        True when every OpenFAST file of the folder is named like one of the paper's DLCs (at
        least one), or when ``pattern`` finds the file of at least one DLC and the folder has
        no OpenFAST file beside those it finds.
    """
    from workbench.data.openfast.record import dlc_file

    files = openfast_files(directory)
    names = {d.lower() for d in dlc_names_paper()}
    if files and all(p.stem.lower() in names for p in files):
        return True
    try:
        found = {f.absolute() for d in dlc_names_paper() if (f := dlc_file(directory, pattern, d))}
    except ConfigError:  # no {dlc}: a name of your own runs' folder, not of the matrix
        return False
    return bool(found) and all(p.absolute() in found for p in files)


def case_file(directory: Path, given: str | Path | None = None) -> Path | None:
    """The case file to use: the one given, else the first of :data:`CASE_FILES` present.

    Parameters
    ----------
    directory : Path
        The runs' folder (a relative ``given`` path is tried there too).
    given : str or Path, optional
        The case file named on the command line (``data.cases``).

    Returns
    -------
    Path or None
        None: no case file (zero-config).
    """
    if given not in (None, ""):
        p = Path(given).expanduser()
        p = p if p.is_absolute() or p.exists() else directory / p
        if not p.is_file():
            raise DataError(f"the case file {str(given)!r} does not exist.")
        return p
    return next((directory / n for n in CASE_FILES if (directory / n).is_file()), None)


def folder_catalogue(
    directory: str | Path,
    cases: str | Path | None = None,
    *,
    warmup_s: float = WARMUP_S,
    segment_s: float = SEGMENT_S,
    pattern: str = "{dlc}.outb",
) -> Catalogue:
    """The samples of a folder of OpenFAST runs (module docstring).

    Parameters
    ----------
    directory : str or Path
        The folder.
    cases : str or Path, optional
        A case file (YAML or CSV); default: ``cases.yaml|yml|csv`` in the folder, else
        zero-config.
    warmup_s, segment_s : float
        Zero-config warm-up and segment length, s.
    pattern : str
        The per-DLC file name of a folder of the paper's matrix (:func:`is_paper_folder`).

    Returns
    -------
    Catalogue
        Named after the folder; the paper's when the folder is the paper's matrix.

    Raises
    ------
    DataError
        A missing folder, no OpenFAST file, a bad case file or entry, a record too short.
    """
    d = Path(directory).expanduser().resolve()
    if not d.is_dir():
        raise DataError(f"the OpenFAST folder {d} does not exist.")
    cf = case_file(d, cases)
    if cf is None and is_paper_folder(d, pattern):
        from workbench.data.cases import paper_catalogue

        return paper_catalogue()
    if not (warmup_s >= 0 and segment_s > 0):
        raise DataError("warmup_s must be >= 0 and segment_s positive.")
    entries = _read_case_file(cf) if cf is not None else _zero_config(d, warmup_s, segment_s)
    return _catalogue(d, entries, cf)


def _zero_config(d: Path, warmup_s: float, segment_s: float) -> list[dict]:
    files = openfast_files(d)
    if not files:
        raise DataError(
            f"the folder {d} has no OpenFAST output file (.out or .outb) and no case file "
            f"({', '.join(CASE_FILES)})."
        )
    out = []
    for p in files:
        t_first, t_last = record_span(p)
        end = t_last + DT
        if end - t_first < warmup_s + segment_s:
            raise DataError(
                f"{p.name} covers {t_first:g}-{end:g} s: too short for a {segment_s:g} s "
                f"segment after the {warmup_s:g} s warm-up; give a case file with its t0, t1 "
                "or set data.warmup_s, data.segment_s."
            )
        label = re.sub(r"[^A-Za-z0-9_.\-]+", "_", p.stem)  # "semi run-2" -> "semi_run-2"
        out.append({"file": p.name, "t0": end - segment_s, "t1": end, "label": label})
    return out


_SPANS: dict[tuple, tuple[float, float]] = {}


def record_span(p: Path) -> tuple[float, float]:
    """First and last time stamp of an OpenFAST file (read once per file version).

    A record resampled to 40 Hz ends at the last stamp; its samples end at most one 40 Hz step
    (``DT``) later.
    """
    return _span(p)


def _span(p: Path) -> tuple[float, float]:
    from workbench.data.openfast import read_openfast_channels

    st = p.stat()
    key = (str(p.resolve()), st.st_size, st.st_mtime_ns)
    if key not in _SPANS:
        t = read_openfast_channels(p).iloc[:, 0].to_numpy(dtype=float)
        _SPANS[key] = (round(float(t[0]), 6), round(float(t[-1]), 6))
    return _SPANS[key]


def case_file_runs(path: Path, directory: Path) -> list[Path]:
    """The run files a case file names (relative names are in ``directory``).

    Parameters
    ----------
    path : Path
        The case file.
    directory : Path
        The runs' folder.

    Returns
    -------
    list of Path
        One per entry with a ``file`` (none for a case file that cannot be read: reading the
        catalogue says why).
    """
    try:
        entries = _read_case_file(path)
    except DataError:
        return []
    return [directory / str(e["file"]) for e in entries if "file" in e]


def _read_case_file(path: Path) -> list[dict]:
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as e:
        raise DataError(f"could not read the case file {path}: {e}.") from None
    if path.suffix.lower() == ".csv":
        rows = list(csv.DictReader(text.splitlines()))
        rows = [{k.strip(): (v or "").strip() for k, v in r.items() if k} for r in rows]
        return [{k: v for k, v in r.items() if v != ""} for r in rows]
    import yaml

    try:
        doc = yaml.safe_load(text)
    except yaml.YAMLError as e:
        raise DataError(
            f"the case file {path} is not valid YAML: {str(e).splitlines()[0]}."
        ) from None
    if isinstance(doc, dict) and "samples" in doc:
        doc = doc["samples"]
    if not isinstance(doc, list) or not all(isinstance(r, dict) for r in doc):
        raise DataError(
            f"the case file {path} must be a list of samples (file, t0, t1, label), "
            "or a mapping with 'samples:'."
        )
    return doc


def _catalogue(d: Path, entries: list[dict], cf: Path | None) -> Catalogue:
    where = f"the case file {cf.name}" if cf is not None else f"the folder {d}"
    if not entries:
        raise DataError(f"{where} names no sample.")
    samples: dict[str, Sample] = {}
    cases: dict[str, RunCase] = {}
    for i, raw in enumerate(entries, start=1):
        e = _entry(raw, i, where, d)
        label = e["label"]
        if label.lower() in {k.lower() for k in samples}:
            raise DataError(
                f"{where}: sample {i} repeats the label {label!r}; labels must be unique."
            )
        group = str(e.get("group", Path(e["file"]).stem))
        case = cases.get(group) or _run_case(group, d / e["file"], e)
        if case.file != str(d / e["file"]):
            raise DataError(f"{where}: group {group!r} names two files; one group per file.")
        cases[group] = case
        samples[label] = Sample(label, group, group, "", e["t0"], e["t1"], number=i)
    return Catalogue(str(d), samples, cases)


def _entry(raw: dict, i: int, where: str, d: Path) -> dict:
    e = {str(k).strip(): v for k, v in raw.items()}
    unknown = sorted(set(e) - set(REQUIRED) - set(OPTIONAL))
    if unknown:
        raise DataError(
            f"{where}: sample {i} has unknown field(s) {', '.join(unknown)}; expected "
            f"{', '.join(REQUIRED + OPTIONAL)}."
        )
    missing = [k for k in REQUIRED if k not in e or e[k] in (None, "")]
    if missing:
        raise DataError(f"{where}: sample {i} lacks {', '.join(missing)}.")
    label = str(e["label"]).strip()
    if not _LABEL.match(label) or _RESERVED.match(label):
        raise DataError(
            f"{where}: sample {i} label {label!r} must be letters, digits, '_', '.', '-' and not "
            "one of the paper's names (S1..S32, DLC1..DLC8, all)."
        )
    e["label"] = label
    p = d / str(e["file"])
    if not p.is_file():
        have = [q.name for q in openfast_files(d)]
        raise DataError(
            f"{where}: sample {label!r} names the file {e['file']!r}, which is not in {d}"
            f"{close_matches(str(e['file']), have)}."
        )
    for k in ("t0", "t1"):
        try:
            e[k] = float(e[k])
        except (TypeError, ValueError):
            raise DataError(
                f"{where}: sample {label!r} has {k} = {e[k]!r}, not a number of seconds."
            ) from None
    if not (math.isfinite(e["t0"]) and math.isfinite(e["t1"]) and e["t1"] > e["t0"]):
        raise DataError(f"{where}: sample {label!r} needs t0 < t1, got {e['t0']:g}-{e['t1']:g} s.")
    t_first, t_last = record_span(p)
    end = t_last + DT
    if e["t0"] < t_first - 1e-9 or e["t1"] > end + 1e-9:
        raise DataError(
            f"{where}: sample {label!r} needs {e['t0']:g}-{e['t1']:g} s but {p.name} covers "
            f"{t_first:g}-{end:g} s."
        )
    return e


def _run_case(group: str, path: Path, e: dict) -> RunCase:
    def num(k):
        try:
            return float(e[k]) if k in e else math.nan
        except (TypeError, ValueError):
            raise DataError(f"sample {e['label']!r}: {k} = {e[k]!r} is not a number.") from None

    t_first, t_last = record_span(path)
    return RunCase(
        dlc=group,
        description=str(e.get("description", f"OpenFAST run {path.name}")),
        file=str(path),
        wave=str(e.get("wave", "unknown")),
        hs=num("hs"),
        tp=num("tp"),
        wind=str(e.get("wind", "unknown")),
        wind_mean=num("wind_mean"),
        duration=t_last + DT - t_first,
    )
