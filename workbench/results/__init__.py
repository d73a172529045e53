"""Result files: one self-describing netCDF per job, provenance, the job store, combining.

Each job writes ``result.nc`` (the :func:`workbench.estimate.estimate` dataset with the swept
parameters added as length-1 dimensions) and ``run.json`` beside it, both atomically (temporary
file, then rename: :mod:`workbench.fsio`). Provenance — the resolved config (YAML), the
overrides, the git commit and dirty flag, package versions, host, seeds, start/end time, status
and wall time — is in ``run.json`` and in the netCDF attributes (``provenance_*``). No pickles
anywhere.

* :mod:`~workbench.results.provenance`: the run record, the git commit, package versions;
* :mod:`~workbench.results.store`: the content-keyed job store (resume) and the job files;
* :mod:`~workbench.results.execution`: running one job (:func:`execute`);
* :mod:`~workbench.results.combining`: combining a multirun's job files along the swept
  dimensions (:func:`combine`, :func:`collect`), reading job directories.

Nothing here imports Hydra: the entry points hand in plain dicts and strings.
"""

from __future__ import annotations

from workbench.results.combining import (
    ANALYSIS,
    COMBINED,
    NOT_SWEPT,
    SAMPLE_SELECTORS,
    add_swept_dims,
    analyses,
    collect,
    combine,
    job_dirs,
    job_records,
    load_run,
    parse_value,
    swept_from_overrides,
    swept_key,
)
from workbench.results.execution import JobOutcome, execute
from workbench.results.provenance import (
    KEY_SETTINGS,
    PACKAGES,
    git_commit,
    git_state,
    key_settings,
    now_iso,
    package_versions,
    provenance,
    summarize,
)
from workbench.results.store import (
    RESULT,
    RUN_JSON,
    config_hash,
    data_fingerprint,
    encoding_for,
    experiments_dir,
    from_store,
    save_job,
    store_path,
    strip_swept,
)

__all__ = [
    "ANALYSIS",
    "COMBINED",
    "KEY_SETTINGS",
    "NOT_SWEPT",
    "PACKAGES",
    "RESULT",
    "RUN_JSON",
    "SAMPLE_SELECTORS",
    "JobOutcome",
    "add_swept_dims",
    "analyses",
    "collect",
    "combine",
    "config_hash",
    "data_fingerprint",
    "encoding_for",
    "execute",
    "experiments_dir",
    "from_store",
    "git_commit",
    "git_state",
    "job_dirs",
    "job_records",
    "key_settings",
    "load_run",
    "now_iso",
    "package_versions",
    "parse_value",
    "provenance",
    "save_job",
    "store_path",
    "strip_swept",
    "summarize",
    "swept_from_overrides",
    "swept_key",
]
