"""``python -m workbench.tune``: the Hydra entry point of the Optuna studies.

Composes ``conf/tune.yaml`` (the experiment groups the trials start from and ``conf/study/``)
and runs :func:`~workbench.tune.study.run_study`. Bad settings and storage faults end the
command with one sentence on stderr and exit code 2 (in a multirun the failing worker is
logged and the others go on; the exit code reflects it). Ctrl-C ends it with one line and exit
code 130, after its running trial is marked abandoned: the same command resumes the study.
"""

from __future__ import annotations

import logging
import os
import sys

import hydra
from omegaconf import DictConfig

from workbench.cli import INTERRUPTED
from workbench.config import conf_dir, run_hydra_app
from workbench.errors import WorkbenchError
from workbench.tune.export import print_summary
from workbench.tune.study import run_study

log = logging.getLogger("workbench")


@hydra.main(config_path=conf_dir(), config_name="tune", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    multirun = HydraConfig.get().mode == RunMode.MULTIRUN
    try:
        summary = run_study(cfg, [str(o) for o in HydraConfig.get().overrides.task])
    except WorkbenchError as exc:
        if os.environ.get("WORKBENCH_DEBUG"):
            raise
        if multirun:
            log.error(f"worker {cfg.get('worker')} failed: {exc}")
            _FAILED.append("user")
            return
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        if multirun:
            raise
        print(
            f"interrupted: study {cfg.study.name!r} stopped; its running trial is marked "
            "failed and runs again when the same command resumes the study.",
            file=sys.stderr,
        )
        sys.exit(INTERRUPTED)
    print_summary(summary)


_FAILED: list[str] = []


def main() -> int:
    """Entry point of ``python -m workbench.tune`` (exit 2 with one sentence on bad input)."""
    return run_hydra_app(_hydra_main, lambda: list(_FAILED))


if __name__ == "__main__":
    # run the imported module, not this __main__ copy: one set of module globals (the Hydra
    # task, the failure list, what launcher workers unpickle)
    from workbench.tune.__main__ import main as _main

    sys.exit(_main())
