"""The DLC matrix of the paper (Table 1): 8 load cases x 4 segments = 32 samples; and yours.

The paper's matrix is the default :class:`Catalogue`. A folder of your own OpenFAST runs
becomes another (:func:`workbench.data.catalogue.folder_catalogue`); :func:`activate` makes it
the one that sample ids, ``all`` and group names resolve against in this process (the paper's
sample ids still resolve, for the paper's reference numbers).

Each DLC is one 1800 s simulation (:class:`LoadCase`); each sample (:class:`Sample`) is a 40 s
segment of it. The matrix is read from ``dlc_matrix.csv`` (a copy of the workbench spec's
``dlc_matrix.csv``, itself transcribed from Xie et al. 2025, Table 1, with the paper's window
statistics of wind speed and wave elevation).

Choices the paper leaves open, made here and recorded with every dataset:

* Mean wind of the turbulent cases is 10 m/s at hub height (the steady cases' value, and the
  setting of the shared OpenFAST DLC2 run); turbulence intensity 8 % (that run's TurbSim
  setting; the paper's 40 s window std of 0.5-0.95 m/s agree with it). ``turbulence`` may name
  an IEC 61400-1 class instead (``"B"`` gives the NTM of the spec's default).
* The ramps of DLC5 (falling) and DLC6 (rising) are the least-squares straight lines through
  the paper's four window means of each case, extended over 0-1800 s, with 0.5 % turbulence.
* Realisations the paper evidently shares get the same seed: DLC3, DLC4 and DLC8 have
  identical wind statistics in Table 1 (one TurbSim field), DLC4-DLC6 identical wave
  statistics (one wave train).
* JONSWAP peak-shape factor gamma from Hs and Tp as in IEC 61400-3 (annex B).
"""

from __future__ import annotations

import csv
import math
import re
from dataclasses import asdict, dataclass, field
from functools import cache
from importlib import resources
from typing import Literal

from workbench.errors import ConfigError, DataError, close_matches

RECORD_DURATION_S = 1800.0


def iec_jonswap_gamma(hs: float, tp: float) -> float:
    """JONSWAP peak-shape factor from IEC 61400-3-1 (annex B) / DNV-RP-C205 (3.5.5.5).

    Parameters
    ----------
    hs : float
        Significant wave height, m.
    tp : float
        Peak period, s.

    Returns
    -------
    float
        gamma = 5 for Tp/sqrt(Hs) <= 3.6, exp(5.75 - 1.15 Tp/sqrt(Hs)) up to 5, and 1 above.
    """
    r = tp / math.sqrt(hs)
    if r <= 3.6:
        return 5.0
    if r < 5.0:
        return math.exp(5.75 - 1.15 * r)
    return 1.0


@dataclass(frozen=True)
class LoadCase:
    """One design load case: the environment of one 1800 s simulation.

    Parameters
    ----------
    dlc : str
        Name, e.g. ``"DLC2"``.
    description : str
        Table 1's description.
    wave : {"regular", "jonswap", "still"}
        Regular Airy wave (``hs`` is the wave height H, ``tp`` the period), a JONSWAP sea
        (significant height, peak period) or still water.
    hs, tp : float
        Wave height (m) and period (s), both > 0 unless ``wave == "still"``.
    wind : {"steady", "turbulent", "ramp"}
        Hub-height wind model.
    wind_mean : float
        Mean (steady/turbulent) hub-height wind speed, m/s.
    turbulence : float or str
        Turbulence intensity (fraction) or an IEC 61400-1 class letter ("A+", "A", "B", "C")
        for the normal turbulence model.
    ramp : tuple of float, optional
        Hub wind at t = 0 and t = duration for ``wind == "ramp"``, m/s.
    gamma : float, optional
        JONSWAP peak shape; IEC 61400-3 default from Hs and Tp when None.
    wave_seed, wind_seed : int
        Seeds of the random phases.
    current : float
        Uniform current speed along the wave/wind heading, m/s.
    duration : float
        Record length, s.
    """

    dlc: str
    description: str
    wave: Literal["regular", "jonswap", "still"]
    hs: float
    tp: float
    wind: Literal["steady", "turbulent", "ramp"]
    wind_mean: float = 10.0
    turbulence: float | str = 0.08
    ramp: tuple[float, float] | None = None
    gamma: float | None = None
    wave_seed: int = 1
    wind_seed: int = 1
    current: float = 0.0
    duration: float = RECORD_DURATION_S

    def __post_init__(self) -> None:
        if self.wave not in ("regular", "jonswap", "still"):
            raise ConfigError(f"wave must be 'regular', 'jonswap' or 'still', got {self.wave!r}.")
        if self.wind not in ("steady", "turbulent", "ramp"):
            raise ConfigError(f"wind must be 'steady', 'turbulent' or 'ramp', got {self.wind!r}.")
        if self.wave != "still":
            if not (self.hs > 0 and math.isfinite(self.hs)):
                raise ConfigError(
                    f"wave height Hs must be positive, got {self.hs!r} m ({self.dlc})."
                )
            if not (self.tp > 0 and math.isfinite(self.tp)):
                raise ConfigError(
                    f"wave period Tp must be positive, got {self.tp!r} s ({self.dlc})."
                )
        if not (self.duration > 0):
            raise ConfigError(f"duration must be positive, got {self.duration!r} s.")
        if self.wind == "ramp" and (self.ramp is None or len(self.ramp) != 2):
            raise ConfigError(f"a ramp wind needs ramp=(start, end) in m/s ({self.dlc}).")
        if not (self.wind_mean > 0):
            raise ConfigError(f"wind_mean must be positive, got {self.wind_mean!r} m/s.")

    @property
    def jonswap_gamma(self) -> float:
        """Peak-shape factor used for a JONSWAP sea."""
        return self.gamma if self.gamma is not None else iec_jonswap_gamma(self.hs, self.tp)

    def to_dict(self) -> dict:
        """Plain-dict form (for hashing and attributes)."""
        return asdict(self)


@dataclass(frozen=True)
class Sample:
    """One sample of the matrix: a 40 s analysis segment of a load case's record."""

    sample: str
    dlc: str
    case: str
    segment: str
    t_start: float
    t_end: float
    paper: dict = field(default_factory=dict, compare=False, hash=False)
    number: int = field(default=0, compare=False)

    @property
    def index(self) -> int:
        """Sample number (1..32 in the paper's matrix; the position in your catalogue)."""
        return self.number or int(self.sample[1:])


@dataclass(frozen=True)
class RunCase:
    """The group of samples of one file of your own runs (no simulator parameters).

    Parameters
    ----------
    dlc : str
        Group name (the file's stem, or the case file's ``group``); plays the DLC's part.
    description : str
        Free text (the case file's, else the file name).
    file : str
        Path of the OpenFAST output file.
    wave, wind : str
        What the case file says about them (``"unknown"`` otherwise).
    hs, tp, wind_mean : float
        Optional metadata from the case file (NaN when not given).
    duration : float
        Record length, s.
    """

    dlc: str
    description: str
    file: str
    wave: str = "unknown"
    hs: float = math.nan
    tp: float = math.nan
    wind: str = "unknown"
    wind_mean: float = math.nan
    duration: float = math.nan

    def to_dict(self) -> dict:
        """Plain-dict form (attributes)."""
        return asdict(self)


@dataclass(frozen=True)
class Catalogue:
    """Samples and the load cases (groups) they belong to.

    Parameters
    ----------
    name : str
        ``"paper"`` for the paper's matrix, else the folder it describes.
    samples : dict
        Sample id -> :class:`Sample`, in order.
    cases : dict
        Group name -> :class:`LoadCase` (paper) or :class:`RunCase` (your runs).
    """

    name: str
    samples: dict
    cases: dict

    @property
    def is_paper(self) -> bool:
        """The paper's 32-sample matrix."""
        return self.name == "paper"


_ACTIVE: list[Catalogue | None] = [None]


def activate(catalogue: Catalogue | None) -> None:
    """Make ``catalogue`` the one samples resolve against in this process (None: the paper's)."""
    _ACTIVE[0] = None if catalogue is None or catalogue.is_paper else catalogue


def active_catalogue() -> Catalogue:
    """The catalogue samples resolve against (the paper's matrix unless one was activated)."""
    return _ACTIVE[0] or paper_catalogue()


@cache
def paper_catalogue() -> Catalogue:
    """The paper's matrix: 8 DLCs x 4 segments."""
    return Catalogue("paper", _paper_samples(), _paper_cases())


def _samples() -> dict[str, Sample]:
    return active_catalogue().samples


def _cases() -> dict:
    return active_catalogue().cases


@cache
def _rows() -> tuple[dict[str, str], ...]:
    text = resources.files("workbench.data").joinpath("dlc_matrix.csv").read_text()
    return tuple(csv.DictReader(text.splitlines()))


def _num(s: str) -> float | None:
    return float(s) if s not in ("", None) else None


@cache
def _paper_samples() -> dict[str, Sample]:
    out = {}
    for r in _rows():
        paper = {
            k: _num(r[k])
            for k in ("paper_vel_mean", "paper_vel_std", "paper_ele_mean", "paper_ele_std")
        }
        out[r["sample"]] = Sample(
            r["sample"],
            r["dlc"],
            r["case"],
            r["segment"],
            float(r["t_start_s"]),
            float(r["t_end_s"]),
            paper,
        )
    return out


def _ramp_from_windows(dlc: str) -> tuple[float, float]:
    """Least-squares line through the paper's window-mean winds of a ramp DLC, at 0 and 1800 s."""
    pts = [
        ((float(r["t_start_s"]) + float(r["t_end_s"])) / 2, float(r["paper_vel_mean"]))
        for r in _rows()
        if r["dlc"] == dlc
    ]
    n = len(pts)
    mt = sum(t for t, _ in pts) / n
    mu = sum(u for _, u in pts) / n
    slope = sum((t - mt) * (u - mu) for t, u in pts) / sum((t - mt) ** 2 for t, _ in pts)
    return (round(mu - slope * mt, 3), round(mu + slope * (RECORD_DURATION_S - mt), 3))


# Seeds: shared where the paper's Table 1 shows shared realisations (module docstring).
_WAVE_SEED = {
    "DLC1": 1,
    "DLC2": 2,
    "DLC3": 3,
    "DLC4": 4,
    "DLC5": 4,
    "DLC6": 4,
    "DLC7": 7,
    "DLC8": 8,
}
_WIND_SEED = {
    "DLC1": 1,
    "DLC2": 2,
    "DLC3": 3,
    "DLC4": 3,
    "DLC5": 5,
    "DLC6": 6,
    "DLC7": 7,
    "DLC8": 3,
}


@cache
def _paper_cases() -> dict[str, LoadCase]:
    out = {}
    for r in _rows():
        dlc = r["dlc"]
        if dlc in out:
            continue
        wind = r["wind"]
        ramp = _ramp_from_windows(dlc) if wind == "ramp" else None
        out[dlc] = LoadCase(
            dlc=dlc,
            description=r["description"],
            wave=r["wave"],  # type: ignore[arg-type]
            hs=float(r["Hs_m"]),
            tp=float(r["Tp_s"]),
            wind=wind,  # type: ignore[arg-type]
            wind_mean=10.0,
            turbulence=0.005 if wind == "ramp" else 0.08 if wind == "turbulent" else 0.0,
            ramp=ramp,
            wave_seed=_WAVE_SEED[dlc],
            wind_seed=_WIND_SEED[dlc],
        )
    return out


def dlc_names_paper() -> list[str]:
    """The paper's eight DLC names."""
    return list(_paper_cases())


def dlc_names() -> list[str]:
    """The group (DLC) names of the active catalogue, in order."""
    return list(_cases())


def sample_ids() -> list[str]:
    """The sample ids of the active catalogue (S1..S32 for the paper's)."""
    return list(_samples())


def _lookup(key: str, table: dict):
    if key in table:
        return table[key]
    folded = {k.lower(): v for k, v in table.items()}
    return folded.get(key.lower())


def get_sample(sample_id: str | int) -> Sample:
    """Look up a sample by id (``"S5"``, ``"s5"`` or ``5``; your catalogue's labels).

    Raises
    ------
    DataError
        If the id is in neither the active catalogue nor the paper's matrix.
    """
    key = f"S{sample_id}" if isinstance(sample_id, int) else str(sample_id).strip()
    if "@" in key:
        return window_sample(key)
    for table in (_samples(), _paper_samples()):
        smp = _lookup(key, table)
        if smp is not None:
            return smp
    cat = active_catalogue()
    hint = close_matches(key, _samples())
    expected = "S1..S32" if cat.is_paper else f"{_listed(_samples())} (or all)"
    raise DataError(f"unknown sample {sample_id!r}; expected one of {expected}{hint}.")


_WINDOW = re.compile(r"^(?P<group>.+)@(?P<t0>\d+(?:\.\d+)?)-(?P<t1>\d+(?:\.\d+)?)$")


def window_sample(key: str) -> Sample:
    """A sample outside the matrix: any window of a group's record, ``"DLC2@1600-1700"``.

    The paper draws some figures over windows that are no sample of its matrix (Figs. 18-19:
    DLC2 1600-1700 s); ``GROUP@T0-T1`` names such a window of the record of ``GROUP`` (a DLC
    of the paper or a group of your catalogue). Its noise seed derives from ``T0``.

    Raises
    ------
    DataError
        A malformed id, an unknown group or ``T0 >= T1``.
    """
    m = _WINDOW.match(key)
    if m is None:
        raise DataError(
            f"bad window sample {key!r}; expected GROUP@T0-T1 in seconds, e.g. DLC2@1600-1700."
        )
    case = get_case(m["group"])
    t0, t1 = float(m["t0"]), float(m["t1"])
    if not t0 < t1:
        raise DataError(f"window sample {key!r}: its start must be before its end.")
    sample = f"{case.dlc}@{t0:g}-{t1:g}"
    label = next((s.case for s in _samples().values() if s.dlc == case.dlc), case.dlc)
    return Sample(sample, case.dlc, label, "window", t0, t1, number=1000 + int(t0))


def get_case(dlc: str):
    """Look up a load case (group) by name (``"DLC2"``; case-insensitive).

    Returns
    -------
    LoadCase or RunCase

    Raises
    ------
    DataError
        If the name is in neither the active catalogue nor the paper's matrix.
    """
    key = str(dlc).strip()
    for table in (_cases(), _paper_cases()):
        case = _lookup(key, table)
        if case is not None:
            return case
    raise DataError(
        f"unknown DLC {dlc!r}; expected one of {', '.join(_cases())}"
        f"{close_matches(key.upper(), _cases())}."
    )


def _listed(names, most: int = 8) -> str:
    names = list(names)
    head = ", ".join(names[:most])
    return head + (f", ... ({len(names)} in all)" if len(names) > most else "")


def select_samples(selection: str | int | list | tuple | None) -> list[Sample]:
    """Resolve a selection to samples of the active catalogue.

    Parameters
    ----------
    selection : str, int, sequence or None
        ``None`` or ``"all"``: every sample; a group (DLC) name: all its samples; a sample id;
        a window ``"DLC2@1600-1700"`` (:func:`window_sample`); a segment letter set like
        ``"segments:AB"`` (the paper's matrix); or a list of these.

    Returns
    -------
    list of Sample
        In catalogue order, without duplicates.
    """
    if selection is None or (isinstance(selection, str) and selection.lower() == "all"):
        return list(_samples().values())
    items = list(selection) if isinstance(selection, list | tuple) else [selection]
    chosen: dict[str, Sample] = {}
    for item in items:
        for smp in _select_one(str(item).strip(), item):
            chosen[smp.sample] = smp
    order = list(_samples())
    rank = {k: i for i, k in enumerate(order)}
    return sorted(chosen.values(), key=lambda x: rank.get(x.sample, len(order)))


def _select_one(s: str, item) -> list[Sample]:
    samples = _samples()
    if "@" in s:  # a window sample, GROUP@T0-T1
        return [window_sample(s)]
    if _lookup(s, samples) is not None:
        return [_lookup(s, samples)]
    group = _lookup(s, _cases())
    if group is not None or s.upper().startswith("DLC"):
        case = group if group is not None else get_case(s)
        return [smp for smp in samples.values() if smp.dlc == case.dlc]
    if s.lower().startswith("segments:"):
        if not active_catalogue().is_paper:
            raise DataError(
                f"{s!r} selects segments of the paper's matrix; your runs have none: name "
                f"their labels or groups instead ({_listed(samples)})."
            )
        letters = set(s.split(":", 1)[1].upper())
        if not letters or not letters <= set("ABCD"):
            raise DataError(f"segment selection {s!r} must list letters of A, B, C, D.")
        return [smp for smp in samples.values() if smp.segment in letters]
    return [get_sample(item)]
