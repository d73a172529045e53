"""Data sources: the built-in simulator (cached) and folders of OpenFAST output files.

A source turns a :class:`~workbench.data.cases.LoadCase` into a clean *record* (the 1800 s
signals of the schema, no sensor noise). :func:`workbench.data.load_sample` adds sensors and
cuts the sample's segment.
"""

from __future__ import annotations

import logging
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from functools import cache
from pathlib import Path

import xarray as xr

from workbench import __version__
from workbench.data.cache import cached_dataset
from workbench.data.cases import LoadCase
from workbench.errors import DataError

log = logging.getLogger(__name__)


@dataclass(frozen=True)
class BuiltinSource:
    """The built-in reduced-physics simulator (an approximation of OpenFAST).

    Parameters
    ----------
    params : SimulatorParams, optional
        Physics parameters (default: the IEA-15-240-RWT-UMaineSemi deck's values).
    options : SimulationOptions, optional
        Simulation switches.
    current : float, optional
        Override of the load case's current speed, m/s.
    use_cache : bool
        Read and write the on-disk record cache.
    """

    params: object = None
    options: object = None
    current: float | None = None
    use_cache: bool = True
    name: str = field(default="builtin", init=False)

    def _params(self):
        from workbench.data.simulate import SimulatorParams

        return self.params if self.params is not None else SimulatorParams()

    def _options(self):
        from workbench.data.simulate import SimulationOptions

        return self.options if self.options is not None else SimulationOptions()

    def _case(self, case: LoadCase) -> LoadCase:
        if self.current is None:
            return case
        from dataclasses import replace

        return replace(case, current=float(self.current))

    def key(self, case: LoadCase) -> dict:
        """Everything that defines the record (the cache key)."""
        from workbench.data.simulate import generator_version

        return {
            "generator": generator_version(),
            "case": self._case(case).to_dict(),
            "params": self._params().to_dict(),
            "options": asdict(self._options()),
        }

    def record(self, case: LoadCase) -> xr.Dataset:
        """The clean record of a load case (simulated once, then served from the cache)."""
        from workbench.data.simulate import simulate_record

        case = self._case(case)

        def build() -> xr.Dataset:
            log.info(
                "simulating %s (%.0f s at 40 Hz) with the built-in simulator",
                case.dlc,
                case.duration,
            )
            ds = simulate_record(
                case, self._params(), self._options(), model=simulator_model(self._params())
            )
            ds.attrs["workbench_version"] = __version__
            return ds

        if not self.use_cache:
            return build()
        ds, _ = cached_dataset(f"record-{case.dlc}", self.key(case), build)
        return ds

    def is_cached(self, case: LoadCase) -> bool:
        """Whether the record of ``case`` is already in the cache."""
        from workbench.data.cache import cache_dir, key_hash

        return (cache_dir() / f"record-{case.dlc}-{key_hash(self.key(case))}.nc").exists()


@cache
def simulator_model(params):
    """One assembled simulator per parameter set and process (mooring table from the cache).

    Parameters
    ----------
    params : SimulatorParams
        The simulator's parameters.

    Returns
    -------
    FOWTModel
        Cached per parameter set: later calls return the same object.
    """
    from workbench.data.simulate import FOWTModel
    from workbench.data.simulate.mooring import mooring_table

    def build() -> xr.Dataset:
        t = mooring_table(params)
        return xr.Dataset(
            {
                "force": (("surge", "dof"), t["force"]),
                "stiffness": (("surge", "dof", "dof_j"), t["stiffness"]),
            },
            coords={"surge": t["surge"]},
            attrs={"title": "MoorPy mooring table", "units": "N, N m, N/m"},
        )

    key = {"mooring": asdict(params.mooring), "env": asdict(params.env), "v": 1}
    ds, _ = cached_dataset("mooring", key, build)
    table = {
        "surge": ds["surge"].values,
        "force": ds["force"].values,
        "stiffness": ds["stiffness"].values,
    }
    return FOWTModel(params, mooring=table)


@dataclass(frozen=True)
class OpenFASTSource:
    """A folder of OpenFAST output files: one per DLC of the matrix, or your own runs.

    With the paper's matrix active, the file of a DLC is ``pattern`` in ``dir``; for the
    groups of your own runs (:func:`workbench.data.catalogue.folder_catalogue`, activated with
    :func:`workbench.data.cases.activate`, or all at once with :func:`open_runs`) the group
    names its file.

    Parameters
    ----------
    dir : str or Path
        Folder holding e.g. ``DLC1.outb``, ``DLC2.outb``.
    pattern : str
        File name pattern with ``{dlc}``; without an extension ``.outb`` then ``.out`` are tried.
    channel_map : mapping, optional
        Target channel -> file channel name(s), overriding the default aliases.
    angular_rates : {"euler", "inertial"}
        Roll/pitch/yaw rates from OpenFAST's inertial rotational velocities converted to
        Euler-angle rates (default), or used as they are.
    """

    dir: str | Path
    pattern: str = "{dlc}.outb"
    channel_map: Mapping[str, object] | None = None
    angular_rates: str = "euler"
    name: str = field(default="openfast", init=False)

    def key(self, case: LoadCase) -> dict:
        """Provenance of the record (folder, pattern, channel map, angular-rate convention)."""
        return {
            "dir": str(Path(self.dir).resolve()),
            "pattern": self.pattern,
            "channel_map": dict(self.channel_map or {}),
            "angular_rates": self.angular_rates,
            "dlc": case.dlc,
            **({"file": case.file} if hasattr(case, "file") else {}),
        }

    def record(self, case: LoadCase) -> xr.Dataset:
        """Read the DLC's file (or the file of a group of your own runs) into a record."""
        from workbench.data.cases import RunCase
        from workbench.data.openfast import openfast_folder_record, read_openfast

        if isinstance(case, RunCase):  # a catalogue of your own runs names its file
            return read_openfast(
                case.file,
                channel_map=dict(self.channel_map or {}) or None,
                dlc=case.dlc,
                angular_rates=self.angular_rates,
            )
        d = Path(self.dir).expanduser()
        if not d.is_dir():
            raise DataError(
                f"OpenFAST data folder {str(d)!r} does not exist; expected a folder "
                "with one output file per DLC (e.g. DLC1.outb)."
            )
        return openfast_folder_record(
            d,
            case.dlc,
            pattern=self.pattern,
            channel_map=dict(self.channel_map or {}) or None,
            angular_rates=self.angular_rates,
        )

    def is_cached(self, case: LoadCase) -> bool:  # noqa: ARG002 - same interface as BuiltinSource
        """OpenFAST files are read directly (no generation step)."""
        return True


def open_runs(
    directory: str | Path,
    cases: str | Path | None = None,
    *,
    warmup_s: float | None = None,
    segment_s: float | None = None,
    channel_map: Mapping[str, object] | None = None,
) -> OpenFASTSource:
    """A folder of your own OpenFAST runs as the data source, its samples made active.

    Builds the folder's catalogue (a case file, or one sample per file;
    :mod:`workbench.data.catalogue`), activates it for this process, so that sample labels,
    ``"all"`` and group names resolve against it, and returns the source that reads it.

    Parameters
    ----------
    directory : str or Path
        Folder of ``.out`` / ``.outb`` files.
    cases : str or Path, optional
        Case file (YAML or CSV); default ``cases.yaml|yml|csv`` in the folder, else one
        sample per file.
    warmup_s, segment_s : float, optional
        Zero-config warm-up and segment length (defaults 60 s and 40 s).
    channel_map : mapping, optional
        Target channel -> file channel(s).

    Returns
    -------
    OpenFASTSource
    """
    from workbench.data import catalogue as cat
    from workbench.data.cases import activate

    kw = {"warmup_s": cat.WARMUP_S if warmup_s is None else float(warmup_s)}
    kw["segment_s"] = cat.SEGMENT_S if segment_s is None else float(segment_s)
    activate(cat.folder_catalogue(directory, cases, **kw))
    return OpenFASTSource(directory, channel_map=channel_map)


def default_source() -> BuiltinSource:
    """The embedded default: the built-in simulator with the deck's parameters."""
    return BuiltinSource()


__all__ = ["BuiltinSource", "OpenFASTSource", "default_source", "open_runs"]
