"""Hydra callbacks of the workbench (the edge layer): combine a multirun's job files.

``conf/config.yaml`` registers :class:`CollectResults`; at the end of every multirun it runs
:func:`workbench.results.collect` on the sweep directory (``results.nc`` beside the job
directories) and prints a one-screen summary of the jobs. :data:`LAST_SWEEP` tells the entry
point which jobs failed (for its exit code).
"""

from __future__ import annotations

import json
import logging
import sys
import time
from pathlib import Path
from typing import Any

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

log = logging.getLogger("workbench")
#: Outcome of the last multirun in this process: ``dir``, ``results``, ``failed_kinds``.
LAST_SWEEP: dict[str, Any] = {}


class CollectResults(Callback):
    """Combine the job files of a multirun into ``results.nc`` and summarise the jobs."""

    def on_multirun_start(self, config: DictConfig, **kwargs: Any) -> None:
        """Remember the start time and say where the sweep writes."""
        from omegaconf.errors import OmegaConfBaseException

        self._t0 = time.perf_counter()
        LAST_SWEEP.clear()
        try:
            log.info(f"sweep directory: {config.hydra.sweep.dir}")
        except OmegaConfBaseException:
            pass  # a refused sweep name: the launcher reports it in one sentence

    def on_multirun_end(self, config: DictConfig, **kwargs: Any) -> None:
        """Collect the jobs; print the summary; record failures for the exit code."""
        from workbench.cli import console
        from workbench.errors import StorageError, WorkbenchError
        from workbench.results import collect, job_records

        sweep_dir = Path(str(config.hydra.sweep.dir))
        con = console()
        try:
            path, ds = collect(sweep_dir)
        except StorageError as exc:  # the jobs' files are intact; only the combined file is not
            print(f"error: {exc}", file=sys.stderr)
            LAST_SWEEP.update({"dir": str(sweep_dir), "failed_kinds": ["user"]})
            return
        except WorkbenchError as exc:
            con.print(f"[red]could not combine the jobs: {exc}[/red]")
            LAST_SWEEP.update({"dir": str(sweep_dir), "failed_kinds": ["bug"]})
            return
        provs = [prov for _, prov in job_records(sweep_dir)]
        kinds = [p.get("error_kind") or "bug" for p in provs if p.get("status") != "ok"]
        served = sum(1 for p in provs if p.get("served_from"))
        con.print(jobs_table(provs, title=f"sweep {sweep_dir}"))
        wall = time.perf_counter() - getattr(self, "_t0", time.perf_counter())
        con.print(
            f"{len(provs)} job(s): {len(provs) - len(kinds)} ok ({served} from the store), "
            f"{len(kinds)} failed; {wall:.0f} s. Combined: {path}"
        )
        if kinds:
            failed = json.loads(ds.attrs.get("failed_jobs", "[]"))
            for f in failed[:10]:
                con.print(f"[red]failed[/red] {Path(f['dir']).name}: {f['error']}")
        LAST_SWEEP.update({"dir": str(sweep_dir), "results": str(path), "failed_kinds": kinds})


def jobs_table(provs: list[dict], title: str = "") -> object:
    """A rich table of jobs: swept settings, status, overall RMSE and wall time.

    Parameters
    ----------
    provs : list of dict
        The jobs' ``run.json`` records.
    title : str
        Table title.

    Returns
    -------
    rich.table.Table
    """
    from rich.table import Table

    from workbench.summary import fmt

    keys: list[str] = []
    for p in provs:
        keys += [k for k in p.get("swept", {}) if k not in keys]
    tab = Table(title=title)
    for k in keys:
        tab.add_column(k)
    for col in ("status", "samples", "Measure", "DMD prior", "Kalman", "K/M", "wall s"):
        tab.add_column(col, justify="right")
    for p in provs:
        sm = p.get("summary", {})
        status = p.get("status", "?") + (" (store)" if p.get("served_from") else "")
        nums = (
            [str(sm.get("samples", ""))]
            + [fmt(sm[k]) if k in sm else "" for k in ("measure", "dmd_prior", "kalman")]
            + [fmt(sm["ratio"], 3) if "ratio" in sm else ""]
        )
        tab.add_row(
            *(str(p.get("swept", {}).get(k, "")) for k in keys),
            status if status.startswith("ok") else f"[red]{status}[/red]",
            *nums,
            f"{p.get('wall_s', float('nan')):.1f}",
        )
    return tab
