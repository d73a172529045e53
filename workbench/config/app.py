"""The Hydra side of the entry points: the conf/ folder, its resolvers, job hashes, errors.

:func:`run_hydra_app` runs a ``@hydra.main`` app with composition errors as one sentence and
exit code 2 (:func:`one_sentence`); :func:`science_of` is what a job's hash covers.
"""

from __future__ import annotations

import os
import secrets
import sys
import warnings
from collections.abc import Callable
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from workbench.errors import ConfigError
from workbench.fsio import path_component, safe_name

#: Top-level keys that do not change a job's result (excluded from its hash).
OUTPUT_KEYS = ("save", "resume", "sweep_name", "hydra")


def _register_resolvers() -> None:
    """Resolvers of conf/config.yaml that keep output folders inside the experiments folder.

    ``${wb_name:${sweep_name},sweep_name}`` refuses a setting that names a folder but is not a
    plain name (one sentence naming the setting: ``sweep_name``, ``study.name``, ``worker``);
    ``${wb_path:${hydra.job.override_dirname}}`` makes a job folder's name safe (an override
    value such as ``model.name=../../x`` cannot climb out of the sweep folder). Registered on
    import, so launcher workers (joblib, submitit) that unpickle the entry point have them too.
    """
    if not OmegaConf.has_resolver("wb_name"):
        OmegaConf.register_new_resolver("wb_name", lambda v, what: safe_name(v, what))
    if not OmegaConf.has_resolver("wb_path"):
        OmegaConf.register_new_resolver("wb_path", path_component)


_register_resolvers()


def conf_dir() -> str:
    """Absolute path of the packaged ``conf/`` (wheel) or the repository's ``conf/`` (editable)."""
    package = Path(__file__).resolve().parents[1]
    for cand in (package / "conf", package.parent / "conf"):
        if (cand / "config.yaml").exists():
            return str(cand)
    raise RuntimeError("workbench configuration folder 'conf' not found next to the package")


def science_of(cfg: DictConfig) -> dict:
    """The resolved config without the output-only keys (what a job's hash covers).

    The ``analysis`` settings belong to analysis jobs only: an estimation job's hash does not
    change with them.
    """
    d: dict = OmegaConf.to_container(cfg, resolve=True)  # type: ignore[assignment]
    skip = OUTPUT_KEYS if d.get("job") == "analysis" else (*OUTPUT_KEYS, "analysis")
    return {k: v for k, v in d.items() if k not in skip}


def one_sentence(exc: BaseException) -> str:
    """One sentence for a Hydra/OmegaConf composition or override error."""
    from hydra.errors import MissingConfigException

    if isinstance(exc, MissingConfigException) and exc.missing_cfg_file:
        group, _, name = str(exc.missing_cfg_file).rpartition("/")
        opts = list(exc.options or [])
        if group:
            from workbench.errors import close_matches

            return (
                f"unknown {group} option {name!r}{close_matches(name, opts)}; "
                f"expected one of {', '.join(opts)}."
                if opts
                else f"unknown config group {group!r} (in {exc.missing_cfg_file!r})."
            )
    from hydra.errors import ConfigCompositionException, OverrideParseException

    cause: BaseException | None = exc
    while cause is not None:  # a setting refused by a resolver (a path-safe name)
        if isinstance(cause, ConfigError):
            return str(cause)
        cause = cause.__cause__ or cause.__context__
    first = " ".join(str(exc).split("\n")[0].split())
    if isinstance(exc, OverrideParseException):
        return f"cannot parse the override {exc.override!r}: {first.rstrip('.')}."
    if isinstance(exc, ConfigCompositionException) and first.startswith("Could not override '"):
        key = first.split("'")[1]
        cause = str(exc.__cause__ or "")
        if "not in struct" in cause:
            return (
                f"unknown setting {key!r} (`python -m workbench --cfg job` lists the "
                f"settings; +{key}=... adds a new key)."
            )
    text = first
    cause = exc.__cause__
    if cause is not None and str(cause).strip():
        text = f"{text.rstrip('.')}: {str(cause).splitlines()[0].strip()}"
    return text if text.endswith(".") else text + "."


def run_hydra_app(app: Callable[[], object], failed: Callable[[], list] | None = None) -> int:
    """Run a ``@hydra.main`` app; composition errors become one sentence and exit code 2.

    Parameters
    ----------
    app : callable
        The decorated Hydra main function (called without arguments; it parses ``sys.argv``).
    failed : callable, optional
        Returns the kinds of the jobs that failed in a multirun ("user" or "bug"), for the
        exit code: 2 if all were bad input, 1 otherwise.

    Returns
    -------
    int
        The exit code. ``WORKBENCH_DEBUG=1`` re-raises composition errors with the traceback.
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    os.environ["WORKBENCH_LAUNCH_ID"] = secrets.token_hex(3)  # per launch; workers inherit it
    # the tuned-config search path (experiments/studies/conf) may not exist yet: not a problem
    quiet = "ignore:provider=hydra.searchpath in main:UserWarning"
    warnings.filterwarnings("ignore", message="provider=hydra.searchpath in main")
    old = os.environ.get("PYTHONWARNINGS", "")
    if quiet not in old:  # worker processes inherit it
        os.environ["PYTHONWARNINGS"] = f"{old},{quiet}" if old else quiet
    debug = bool(os.environ.get("WORKBENCH_DEBUG"))
    os.environ["HYDRA_FULL_ERROR"] = "1"  # let composition errors reach us (below)
    try:
        from workbench.cli import hold_blas_threads

        hold_blas_threads()
        app()
    except (HydraException, OmegaConfBaseException) as exc:
        if debug:
            raise
        print(f"error: {one_sentence(exc)}", file=sys.stderr)
        return 2
    except (Exception, KeyboardInterrupt) as exc:  # bad input, storage faults, Ctrl-C
        if not debug and composing(exc):
            print(f"error: {composition_failure(exc)}", file=sys.stderr)
            return 2
        from workbench.cli import edge_failure

        failure = edge_failure(exc)
        if failure is None or debug:
            raise
        print(failure[1], file=sys.stderr)
        return failure[0]
    kinds = failed() if failed is not None else []
    if kinds:
        return 2 if set(kinds) == {"user"} else 1
    return 0


def composing(exc: BaseException) -> bool:
    """Whether ``exc`` came from Hydra composing the config, before any job started.

    Some malformed overrides (``model.input_lags.x=1``, ``sensors=5``) make Hydra's or
    OmegaConf's internals raise a plain ValueError or TypeError instead of their own
    exceptions. Such an error is bad input when no frame of the workbench lies between the
    entry point and where it was raised (a job's own code would be one: that is a bug, or
    handled by :func:`workbench.cli.edge_failure`).
    """
    import traceback

    if not isinstance(exc, ValueError | TypeError | KeyError | IndexError):
        return False
    pkg = str(Path(__file__).resolve().parent.parent)
    frames = traceback.extract_tb(exc.__traceback__)[1:]  # [0]: run_hydra_app itself
    return bool(frames) and not any(f.filename.startswith(pkg) for f in frames)


def composition_failure(exc: BaseException) -> str:
    """One sentence for an override Hydra could not apply (:func:`composing`)."""
    overrides = " ".join(a for a in sys.argv[1:] if not a.startswith("-"))
    first = " ".join(str(exc).split("\n")[0].split()).rstrip(".") or type(exc).__name__
    return f"cannot apply the overrides {overrides!r}: {first}."
