"""What a report is built from: stored netCDF results, classified by their content.

``python -m workbench.report RESULTS...`` accepts any mix of

* a sweep directory (its ``results.nc`` and, if present, ``analysis.nc``), or the folder of
  a sweep name (``experiments/sweeps/paper``: its newest collected launch);
* a combined ``results.nc`` or a single job's ``result.nc`` (estimation results: they hold
  ``rmse_overall``);
* a paper analysis (``analysis.nc`` or the ``result.nc`` of a ``job=analysis`` job:
  ``result_kind = "paper_analysis"``, :mod:`workbench.analysis`);
* an Optuna study export (``trials.nc`` or its study directory, :mod:`workbench.tune`).

Nothing is simulated or estimated here. A file that cannot be read or classified, two
estimation results, or no estimation result at all give one sentence naming what to run.

Damaged files are caught at two points. Opening reads the header and the coordinates, so a
truncated file, random bytes or a damaged header fail in :func:`load_inputs`. The data
variables are read lazily (a paper sweep's results.nc is ~0.8 GB), so a damaged chunk fails
only when a table or figure reads that variable: :func:`reading` turns that failure into one
sentence naming the file and the variable.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import xarray as xr

from workbench.errors import DataError
from workbench.fsio import guarded

#: The command that produces everything the reference report needs.
PAPER_COMMAND = "python -m workbench +sweep=paper"


class MissingInput(DataError):
    """An item needs an input kind that was not given: listed under "Not in this report"."""


@dataclass
class Inputs:
    """The datasets a report is built from (each with the path it was read from).

    Attributes
    ----------
    results : xarray.Dataset or None
        Estimation results (a combined sweep or one job), length-1 swept dims squeezed.
    analysis : xarray.Dataset or None
        The paper's single-window analyses.
    study : xarray.Dataset or None
        An Optuna study export.
    paths : dict
        ``results``/``analysis``/``study`` -> the file read.
    """

    results: xr.Dataset | None = None
    analysis: xr.Dataset | None = None
    study: xr.Dataset | None = None
    paths: dict[str, Path] = field(default_factory=dict)

    def need(self, kind: str, variables: tuple[str, ...], what: str) -> xr.Dataset:
        """The dataset of ``kind``, checked to hold ``variables`` (for ``what``).

        Parameters
        ----------
        kind : {"results", "analysis", "study"}
            Which input.
        variables : tuple of str
            Variables the caller needs.
        what : str
            What they are needed for (named in the error).

        Returns
        -------
        xarray.Dataset

        Raises
        ------
        MissingInput
            The input is absent (the item is left out of the report).
        DataError
            The input lacks a variable (a file of another version: the build fails).
        """
        ds = getattr(self, kind)
        if ds is None:
            raise MissingInput(f"{what} needs {HOW[kind]}")
        missing = [v for v in variables if v not in ds.variables]
        if missing:
            raise DataError(
                f"{str(self.paths[kind])!r} lacks the variable {missing[0]!r} needed for {what}; "
                f"it was written by another version or is not {HOW[kind]}"
            )
        return ds


#: The command that writes each kind of input again.
REMEDY = {"results": PAPER_COMMAND, "analysis": PAPER_COMMAND, "study": "python -m workbench.tune"}

HOW = {
    "results": f"estimation results (a sweep's results.nc: run `{PAPER_COMMAND}` first).",
    "analysis": (
        "the paper analyses (analysis.nc of the paper sweep, or "
        "`python -m workbench +point=figures`)."
    ),
    "study": "an Optuna study export (trials.nc: run `python -m workbench.tune` first).",
}


def _open(path: Path) -> xr.Dataset:
    """Open lazily (a paper sweep's results.nc is ~0.8 GB, mostly masked series).

    Any failure to open is the file's: truncated, damaged, another format, or unreadable.
    """
    try:
        return xr.open_dataset(path)
    except Exception as exc:  # the netCDF and HDF5 libraries raise many kinds
        why = "it is truncated, damaged or not netCDF"
        if isinstance(exc, PermissionError):
            why = "permission denied"
        raise DataError(
            f"{str(path)!r} is not a readable netCDF file ({why}); write it again with the "
            f"command that made it (`{PAPER_COMMAND}` for a sweep)."
        ) from exc


@contextmanager
def reading(inp: Inputs) -> Iterator[None]:
    """Turn a failure to read an input's data inside the block into one sentence.

    Parameters
    ----------
    inp : Inputs
        The inputs the block reads.

    Raises
    ------
    DataError
        The netCDF library failed to read a variable (``NetCDF: HDF error``: a damaged chunk);
        the sentence names the file and the variable, as found in the traceback (xarray's
        array wrapper holds its data store, which knows the file), else every input.
    """
    try:
        yield
    except (OSError, RuntimeError) as exc:
        where = _failed_read(exc.__traceback__)
        if where is None and "NetCDF" not in str(exc) and "HDF" not in str(exc):
            raise
        raise _damaged(inp, where, exc) from exc


def _failed_read(tb: TracebackType | None) -> tuple[str, str] | None:
    """(file, variable) of the innermost xarray netCDF array read in a traceback."""
    found = None
    while tb is not None:
        obj = tb.tb_frame.f_locals.get("self")
        store = getattr(obj, "datastore", None)
        name = getattr(store, "_filename", None)
        if isinstance(name, str):
            found = (name, str(getattr(obj, "variable_name", "?")))
        tb = tb.tb_next
    return found


def _damaged(inp: Inputs, where: tuple[str, str] | None, exc: BaseException) -> DataError:
    if where is None:
        files = " or ".join(repr(str(p)) for p in inp.paths.values())
        return DataError(f"the data of {files} cannot be read ({exc}): a file is damaged.")
    path, var = where
    kind = next((k for k, p in inp.paths.items() if str(p) == path or _same(p, path)), None)
    cmd = REMEDY.get(kind, PAPER_COMMAND)
    return DataError(
        f"{path!r} is damaged: its variable {var!r} cannot be read ({exc}); write it again "
        f"(`{cmd}`)."
    )


def _same(a: Path, b: str) -> bool:
    try:
        return Path(a).resolve() == Path(b).resolve()
    except OSError:
        return False


def _kind(ds: xr.Dataset) -> str | None:
    if ds.attrs.get("result_kind") == "paper_analysis":
        return "analysis"
    if "trial" in ds.dims and any(str(v).startswith("objective_") for v in ds.data_vars):
        return "study"
    if "rmse_overall" in ds.variables:
        return "results"
    return None


def _squeeze_swept(ds: xr.Dataset) -> xr.Dataset:
    """Drop length-1 swept dimensions (a single job's parameters) but keep sample/estimator."""
    keep = {"sample", "estimator", "variable", "group", "horizon", "step", "dlc", "trial"}
    return ds.squeeze([d for d in ds.dims if ds.sizes[d] == 1 and d not in keep], drop=False)


def expand(arg: str | Path) -> list[Path]:
    """The files an argument names (a sweep or study directory expands to its netCDF files).

    Parameters
    ----------
    arg : str or Path
        A file or a directory.

    Returns
    -------
    list of Path

    Raises
    ------
    DataError
        The path does not exist, or a directory holds none of the expected files.
    """
    p = Path(arg)
    if not p.exists():
        raise DataError(f"{str(p)!r} does not exist; run `{PAPER_COMMAND}` first.")
    if p.is_file():
        return [p]
    found = [p / n for n in ("results.nc", "analysis.nc", "trials.nc") if (p / n).exists()]
    several = sorted(p.glob("analysis_*.nc"))  # several analysis jobs: pass one explicitly
    found += several if len(several) == 1 else []
    if not found and (p / "result.nc").exists():
        found = [p / "result.nc"]
    if not found:  # a sweep name's folder: its newest launch that was collected
        with guarded("read the folder", p):
            launches = sorted(d for d in p.iterdir() if d.is_dir() and (d / "results.nc").exists())
        if launches:
            return expand(launches[-1])
    if not found:
        raise DataError(
            f"{str(p)!r} holds no results.nc, analysis.nc, trials.nc or result.nc; "
            f"run `{PAPER_COMMAND}` (or `python -m workbench.runs collect {p}`) first."
        )
    return found


def load_inputs(args: list[str | Path]) -> Inputs:
    """Read and classify the report's inputs.

    Parameters
    ----------
    args : list of str or Path
        Files or directories (module docstring).

    Returns
    -------
    Inputs

    Raises
    ------
    DataError
        Unreadable or unclassifiable files, or two inputs of one kind. Any one kind is enough:
        the report builds what it covers and lists the rest.
    """
    if not args:
        raise DataError(f"no results given; run `{PAPER_COMMAND}` and pass its sweep directory.")
    inp = Inputs()
    for arg in args:
        for path in expand(arg):
            ds = _open(path)
            kind = _kind(ds)
            if kind is None:
                raise DataError(
                    f"{str(path)!r} is neither estimation results, a paper analysis nor a study "
                    "export (no rmse_overall, result_kind or trial dimension)."
                )
            if getattr(inp, kind) is not None:
                raise DataError(
                    f"two {kind} inputs ({str(inp.paths[kind])!r} and {str(path)!r}); "
                    "a report takes one of each (combine sweeps with `python -m workbench.runs "
                    "collect`)."
                )
            setattr(inp, kind, _squeeze_swept(ds) if kind != "study" else ds)
            inp.paths[kind] = path
    return inp
