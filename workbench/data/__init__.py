"""Where signals come from: the built-in simulator, OpenFAST files, sensors, the DLC matrix.

The one entry point for data is :func:`load_sample`::

    from workbench.data import load_sample
    ds = load_sample("S5")                   # 40 s segment of DLC2 + 20 s of history, 40 Hz
    full = load_sample("S5", span="record")  # the whole 1800 s record, same noise realisation

Both carry the 16 truth states, the 2 inputs, the noisy measurements ``<state>_meas``, CF
attributes on every variable, an ``in_segment`` flag, and attributes naming the sample, DLC,
segment, seeds, source and generator version.

A job that loads several samples of one record (the four segments of a DLC) reads the
record once inside :func:`shared_records`::

    with shared_records(sample_ids(), source):
        for s in sample_ids():
            ds = load_sample(s, source=source, span="record")

Stuck sensors are refused, never estimated through: :func:`check_frozen` (a channel that
repeats one value for 10 s or more over the stretch an estimation uses, truth or measurement)
and :func:`flat_channels` (std at most 1e-9 of the mean's magnitude, which
:meth:`Scaler.fit` applies); see :mod:`workbench.data.checks` for the thresholds and the
margins measured on real OpenFAST runs.
"""

from __future__ import annotations

from collections import Counter
from collections.abc import Iterator, Sequence
from contextlib import contextmanager
from contextvars import ContextVar
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from workbench.data.cases import (
    LoadCase,
    Sample,
    dlc_names,
    get_case,
    get_sample,
    sample_ids,
    select_samples,
)
from workbench.data.checks import check_frozen, flat_channels
from workbench.data.schema import DT, INPUTS, STATES, input_matrix, state_matrix
from workbench.data.sensors import Scaler, SensorModel, apply_sensors
from workbench.data.sources import BuiltinSource, OpenFASTSource, default_source, open_runs
from workbench.errors import ConfigError, DataError

__all__ = [
    "BuiltinSource",
    "DT",
    "INPUTS",
    "LoadCase",
    "OpenFASTSource",
    "open_runs",
    "STATES",
    "Sample",
    "Scaler",
    "SensorModel",
    "check_frozen",
    "dlc_names",
    "flat_channels",
    "generate_records",
    "get_case",
    "get_sample",
    "input_matrix",
    "load_record",
    "load_sample",
    "sample_ids",
    "select_samples",
    "shared_records",
    "state_matrix",
]


def load_record(dlc: str, source: BuiltinSource | OpenFASTSource | None = None) -> xr.Dataset:
    """The clean 1800 s record of one DLC (no sensor noise).

    Parameters
    ----------
    dlc : str
        ``"DLC1"`` .. ``"DLC8"``.
    source : BuiltinSource or OpenFASTSource, optional
        Default: the built-in simulator.

    Returns
    -------
    xarray.Dataset
        States, inputs and auxiliary channels at 40 Hz.
    """
    return (source or default_source()).record(get_case(dlc))


@dataclass
class _RecordPlan:
    """Records a block reads once: loads still due per DLC, and the records kept for them."""

    source: object
    due: Counter
    kept: dict[str, xr.Dataset] = field(default_factory=dict)


_PLAN: ContextVar[_RecordPlan | None] = ContextVar("workbench_record_plan", default=None)


@contextmanager
def shared_records(
    samples: Sequence[str | int | Sample], source: BuiltinSource | OpenFASTSource | None = None
) -> Iterator[None]:
    """Read each record once while :func:`load_sample` serves the given samples from ``source``.

    Inside the block, the first :func:`load_sample` of a DLC's sample reads the record and the
    others of the same DLC reuse it; the record is dropped as soon as the last of its samples
    has been served, so at most the records still due stay in memory (one at a time for
    samples in matrix order) and none outlives the block. The results are those of separate
    loads: the same record, the same noise realisations. The shared record's arrays are
    read-only, so a caller that writes into a returned dataset's truth or input channels in
    place gets an error instead of changing the next sample (copy first, as
    :func:`workbench.data.prepared.prepare` does). Loads from another source object, or
    beyond the samples given, read the record as usual.

    Parameters
    ----------
    samples : sequence of str, int or Sample
        The samples the block will load (each once; a repeat counts as another load).
    source : BuiltinSource or OpenFASTSource, optional
        The source object the loads will pass (the same object; default: the built-in
        simulator, for loads that pass none).

    Yields
    ------
    None
    """
    due = Counter((s if isinstance(s, Sample) else get_sample(s)).dlc for s in samples)
    token = _PLAN.set(_RecordPlan(source, due))
    try:
        yield
    finally:
        _PLAN.reset(token)  # the kept records go with the plan


def _record(smp: Sample, source) -> xr.Dataset:
    """The clean record of a sample's DLC: read, or shared inside :func:`shared_records`."""
    plan = _PLAN.get()
    if plan is None or plan.source is not source or plan.due[smp.dlc] <= 0:
        return (source or default_source()).record(get_case(smp.dlc))
    rec = plan.kept.get(smp.dlc)
    if rec is None:
        rec = (source or default_source()).record(get_case(smp.dlc))
        for var in rec.data_vars.values():  # shared: a write in place must not reach the next
            if isinstance(var.data, np.ndarray):
                var.data.flags.writeable = False
        plan.kept[smp.dlc] = rec
    plan.due[smp.dlc] -= 1
    if plan.due[smp.dlc] == 0:
        del plan.kept[smp.dlc]  # its last sample: nothing keeps the record alive past this one
    return rec


def load_sample(
    sample: str | int | Sample,
    *,
    source: BuiltinSource | OpenFASTSource | None = None,
    sensors: SensorModel | None = None,
    span: str = "segment",
    history_s: float = 20.0,
) -> xr.Dataset:
    """Truth, inputs and noisy measurements of one sample of the DLC matrix.

    Parameters
    ----------
    sample : str, int or Sample
        ``"S1"`` .. ``"S32"``.
    source : BuiltinSource or OpenFASTSource, optional
        Where the record comes from (default: the built-in simulator).
    sensors : SensorModel, optional
        Sensor noise, layout, dropouts and outliers (default: sigma = 0.5 normalized on all
        16 states, as the paper).
    span : {"segment", "record"}
        ``"segment"``: the sample's 40 s analysis segment preceded by ``history_s`` seconds of
        the same record (windowed identification needs the past); ``"record"``: the whole
        1800 s record.
    history_s : float
        Seconds of history kept before the segment (``span="segment"``).

    Returns
    -------
    xarray.Dataset
        At 40 Hz with variable ``in_segment`` (1 inside the 40 s analysis segment) and
        attributes ``sample``, ``dlc``, ``segment``, ``segment_start_s``, ``segment_end_s``,
        ``noise_seed``, ``source``, ``generator_version`` and the seeds of the record.

    Raises
    ------
    DataError
        Unknown sample, a record that does not cover the segment, or a bad span.
    """
    smp = sample if isinstance(sample, Sample) else get_sample(sample)
    if span not in ("segment", "record"):
        raise ConfigError(f"span must be 'segment' or 'record', got {span!r}.")
    if not (history_s >= 0):
        raise ConfigError(f"history_s must be non-negative, got {history_s!r} s.")
    sensors = sensors or SensorModel()
    rec = _record(smp, source)
    t = rec["time"].values
    i0 = int(round((smp.t_start - t[0]) / DT))
    i1 = int(round((smp.t_end - t[0]) / DT))  # exclusive: 40 s = 1600 samples
    if i0 < 0 or i1 > t.size:
        raise DataError(
            f"the {smp.dlc} record covers {t[0]:.1f}-{t[-1]:.1f} s but sample "
            f"{smp.sample} needs {smp.t_start:.0f}-{smp.t_end:.0f} s."
        )
    seed = sensors.seed if sensors.seed is not None else 10000 + smp.index
    ds = apply_sensors(rec, sensors, reference=slice(t[i0], t[i1 - 1]), seed=seed)
    flag = xr.zeros_like(ds["time"], dtype="int8")
    flag[i0:i1] = 1
    ds["in_segment"] = flag.assign_attrs(
        long_name="inside the sample's 40 s analysis segment",
        units="1",
        flag_values="0 1",
        flag_meanings="history segment",
        role="auxiliary",
    )
    ds.attrs.update(
        {
            "sample": smp.sample,
            "dlc": smp.dlc,
            "segment": smp.segment,
            "case": smp.case,
            "segment_start_s": float(t[i0]),
            "segment_end_s": float(t[i1 - 1] + DT),
            "span": span,
            "history_s": float(history_s) if span == "segment" else float(t[i0] - t[0]),
        }
    )
    if span == "segment":
        j0 = max(0, i0 - int(round(history_s / DT)))
        ds = ds.isel(time=slice(j0, i1))
    return ds


def generate_records(
    dlcs: list[str] | None = None, source: BuiltinSource | None = None, progress: bool = True
) -> list[xr.Dataset]:
    """Generate (or load from the cache) the records of several DLCs, with a progress bar.

    Parameters
    ----------
    dlcs : list of str, optional
        Default: all eight.
    source : BuiltinSource, optional
        Default: the built-in simulator.
    progress : bool
        Show a rich progress bar on stderr.

    Returns
    -------
    list of xarray.Dataset
        One record per DLC, in the order given.
    """
    src = source or default_source()
    names = dlcs or dlc_names()
    cases = [get_case(d) for d in names]
    if not progress:
        return [src.record(c) for c in cases]
    from rich.progress import BarColumn, Progress, TextColumn, TimeElapsedColumn

    out = []
    with Progress(
        TextColumn("{task.description}"),
        BarColumn(),
        TextColumn("{task.completed}/{task.total}"),
        TimeElapsedColumn(),
        transient=False,
    ) as bar:
        task = bar.add_task("records", total=len(cases))
        for c in cases:
            cached = src.is_cached(c)
            bar.update(task, description=f"{'loading' if cached else 'simulating'} {c.dlc}")
            out.append(src.record(c))
            bar.advance(task)
        bar.update(task, description="records ready")
    return out
