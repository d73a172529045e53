"""``python -m workbench``: the Hydra entry point of one experiment or a sweep of them.

The default job is the paper's headline experiment: sample S5 (DLC2) on the built-in
simulator, W-DMD rank 6 with L = 100, ASTKF (with KF, STF, Sage–Husa and RTS alongside), the
causal measurement protocol, sigma = 0.5 sensor noise. It prints a table like the paper's
Table 4 (a Table-3-like one for several samples) and writes ``result.nc`` and ``run.json``
into the run directory (:mod:`workbench.results`).

``python -m workbench +sweep=rank`` (or ``-m key=a,b``) is a Hydra multirun: one job per
setting, each with its own files; a callback combines them into ``results.nc`` at the end
(:mod:`workbench.hydra_callbacks`). A job whose identical config finished before is served
from the job store (``resume=false`` recomputes). A failed job is recorded and the others go
on; the exit code is 2 when jobs failed on bad input, 1 on other failures.

Hydra stops here: the configuration becomes plain dataclasses and dicts, and the numerical
layers never see a ``DictConfig``.
"""

from __future__ import annotations

import logging
import os
import secrets
import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from workbench.errors import ConfigError, WorkbenchError

log = logging.getLogger("workbench")
#: Top-level keys that do not change a job's result (excluded from its hash).
OUTPUT_KEYS = ("save", "resume", "sweep_name", "hydra")
#: Series kept by ``series: auto`` in jobs of more than four samples (Table 4's S6, the
#: time-series figures' S1 and S5).
SHOWCASE = ("S1", "S5", "S6")


def _conf_dir() -> str:
    """Absolute path of the packaged ``conf/`` (wheel) or the repository's ``conf/`` (editable)."""
    here = Path(__file__).resolve().parent
    for cand in (here / "conf", here.parent / "conf"):
        if (cand / "config.yaml").exists():
            return str(cand)
    raise RuntimeError("workbench configuration folder 'conf' not found next to the package")


def _num(cfg: DictConfig, path: str, kind: type, *, optional: bool = False):
    """The setting at ``path`` as ``kind`` (int, float or bool), or one clear ConfigError."""
    node: object = cfg
    for part in path.split("."):
        node = node.get(part) if isinstance(node, DictConfig) else None
    if node is None and optional:
        return None
    try:
        if kind is bool:
            if isinstance(node, bool):
                return node
            raise TypeError
        if kind is int:
            if isinstance(node, bool) or (isinstance(node, float) and not node.is_integer()):
                raise TypeError
            return int(node)  # type: ignore[arg-type]
        if isinstance(node, bool):
            raise TypeError
        return float(node)  # type: ignore[arg-type]
    except (TypeError, ValueError):
        what = {int: "an integer", float: "a number", bool: "true or false"}[kind]
        raise ConfigError(f"{path} must be {what}, got {node!r}.") from None


def source_from_cfg(cfg: DictConfig):
    """Build the data source of a ``data`` config group entry."""
    from workbench.data import BuiltinSource, OpenFASTSource

    kind = cfg.get("source")
    if kind == "builtin":
        return BuiltinSource(current=cfg.get("current"), use_cache=bool(cfg.get("use_cache", True)))
    if kind == "openfast":
        if cfg.get("dir") in (None, "???") or OmegaConf.is_missing(cfg, "dir"):
            raise ConfigError("data=openfast needs data.dir=<folder with DLC1.outb, ...>.")
        cm = cfg.get("channel_map")
        cmap = OmegaConf.to_container(cm, resolve=True) if isinstance(cm, DictConfig) else cm
        return OpenFASTSource(
            cfg.dir, pattern=cfg.get("pattern", "{dlc}.outb"), channel_map=cmap or None
        )
    raise ConfigError(f"unknown data source {kind!r}; expected 'builtin' or 'openfast'.")


def sensors_from_cfg(cfg: DictConfig):
    """Build the sensor model of a ``sensors`` config group entry."""
    from workbench.data import SensorModel

    d = OmegaConf.to_container(cfg, resolve=True)
    try:
        return SensorModel(**d)  # type: ignore[arg-type]
    except TypeError as exc:
        raise ConfigError(f"bad sensors settings: {exc}.") from None


def samples_from_cfg(cfg: DictConfig) -> list[str]:
    """The sample ids of the ``case`` group (``samples``: an id, a DLC, ``all`` or a list)."""
    from workbench.data.cases import select_samples

    sel = cfg.case.get("samples")
    if isinstance(sel, DictConfig) or sel is None:
        raise ConfigError("case.samples must be a sample id, a DLC name, 'all' or a list of them.")
    items = OmegaConf.to_container(sel) if not isinstance(sel, str | int) else sel
    return [s.sample for s in select_samples(items)]


def series_from_cfg(cfg: DictConfig, samples: list[str]) -> bool | tuple[str, ...]:
    """Which samples keep their time series (``series``: auto, all, none or a list)."""
    sel = cfg.get("series", "auto")
    if sel in ("all", True):
        return True
    if sel in ("none", False, None):
        return False
    if sel == "auto":
        return True if len(samples) <= 4 else tuple(s for s in SHOWCASE if s in samples)
    if isinstance(sel, str):
        sel = [sel]
    from workbench.data.cases import select_samples

    return tuple(s.sample for s in select_samples(list(sel)))


def estimation_config_from_cfg(cfg: DictConfig, samples: list[str] | None = None):
    """The :class:`~workbench.estimate.EstimationConfig` of the model/filter/protocol groups."""
    from workbench.estimate import EstimationConfig
    from workbench.filters.kalman import preset
    from workbench.models.windowed import WindowConfig

    m, f = cfg.model, cfg.filter
    lags = m.get("input_lags", [0])
    window = WindowConfig(
        length=_num(cfg, "model.window", int),
        step=_num(cfg, "model.step", int),
        rank=_num(cfg, "model.rank", int),
        method=str(m.method),
        ridge=_num(cfg, "model.ridge", float),
        p=_num(cfg, "model.p", int, optional=True),
        refresh=str(m.refresh),
        every_n=_num(cfg, "model.every_n", int),
        source=str(cfg.protocol.identify_on),
        iv_lags=int(m.get("iv_lags", 2)),
        tlsq_rank=_num(cfg, "model.tlsq_rank", int, optional=True),
        kinematic=bool(m.get("kinematic", False)),
        stabilize=_num(cfg, "model.stabilize", float, optional=True),
        input_lags=tuple(int(v) for v in (lags if lags is not None else [0])),
        control=bool(m.get("control", True)),
        delays=_num(cfg, "model.delays", int, optional=True) or 1,
    )
    floats = (
        "rho",
        "beta",
        "lambda_max",
        "alpha",
        "eps",
        "threshold_k",
        "horizon_s",
        "average_s",
        "calibration_s",
    )
    shared = {k: _num(cfg, f"filter.{k}", float) for k in floats}
    shared.update({k: f[k] for k in ("weight", "q_form")})
    shared.update({k: _num(cfg, f"filter.{k}", bool) for k in ("adapt_r", "psd_estimators")})
    variants = tuple(preset(str(name), **shared) for name in f.variants)
    return EstimationConfig(
        window=window,
        filters=variants,
        primary=str(f.primary),
        protocol=str(cfg.protocol.identify_on),
        smoother=bool(f.smoother),
        history_s=max(_num(cfg, "case.history_s", float), float(m.get("min_history_s", 0.0))),
        segment_s=_num(cfg, "case.segment_s", float),
        coordinates=str(f.get("coordinates", "full")),
        keep_series=series_from_cfg(cfg, samples) if samples is not None else True,
    )


def science_of(cfg: DictConfig) -> dict:
    """The resolved config without the output-only keys (what a job's hash covers)."""
    d = OmegaConf.to_container(cfg, resolve=True)
    return {k: v for k, v in d.items() if k not in OUTPUT_KEYS}  # type: ignore[union-attr]


def _summary_line(outcome, swept: dict, wall: float) -> str:
    label = " ".join(f"{k}={v}" for k, v in swept.items()) or "job"
    if outcome.status != "ok":
        return f"{label}: FAILED - {outcome.prov.get('error', '')}"
    sm = outcome.prov["summary"]
    how = "from the store" if outcome.served else f"{wall:.1f} s"
    return (
        f"{label}: {sm['samples']} sample(s), Measure {sm['measure']:.4f} -> DMD prior "
        f"{sm['dmd_prior']:.4f} -> {sm['primary']} {sm['kalman']:.4f} "
        f"(Kalman/Measure {sm['ratio']:.3f}) [{how}]"
    )


def run(cfg: DictConfig) -> int:
    """Run one job: estimate the configured samples, save the result, report it.

    Returns
    -------
    int
        0 when the job finished, 2 when it failed on bad input (multirun: recorded, not raised),
        1 when it failed otherwise.
    """
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    from workbench.cli import console
    from workbench.estimate import estimate
    from workbench.results import execute, swept_from_overrides
    from workbench.tables import results_table, samples_table

    t0 = time.perf_counter()
    hc = HydraConfig.get()
    multirun = hc.mode == RunMode.MULTIRUN
    job_dir = Path(hc.runtime.output_dir)
    overrides = [str(o) for o in hc.overrides.task]
    swept = swept_from_overrides(overrides) if multirun else {}
    save = _num(cfg, "save", bool)

    def compute():
        samples = samples_from_cfg(cfg)
        est_cfg = estimation_config_from_cfg(cfg, samples)
        return estimate(
            samples,
            est_cfg,
            source=source_from_cfg(cfg.data),
            sensors=sensors_from_cfg(cfg.sensors),
            progress=log.info,
        )

    outcome = execute(
        compute,
        science=science_of(cfg),
        config_yaml=OmegaConf.to_yaml(cfg, resolve=True),
        overrides=overrides,
        swept=swept,
        job_dir=job_dir,
        resume=_num(cfg, "resume", bool),
        catch=multirun,
        save=save,
    )
    wall = time.perf_counter() - t0
    if multirun:
        line = _summary_line(outcome, swept, wall)
        (log.info if outcome.status == "ok" else log.error)(line)
        if outcome.status != "ok":
            return 2 if outcome.prov.get("error_kind") == "user" else 1
        return 0
    ds = outcome.ds
    con = console()
    if ds.sizes.get("sample", 1) == 1:
        con.print(results_table(ds))
        sample = str(ds["sample"].values[0])
        others = [
            m
            for m in ("kf", "stf", "sage_husa", "astkf", "rts", "physics_kf")
            if m in ds["estimator"].values and m != ds.attrs["primary_filter"]
        ]
        ratios = ", ".join(
            f"{m} {float(ds['ratio_to_measure'].sel(sample=sample, estimator=m)):.3f}"
            for m in others
        )
        con.print(f"Kalman/Measure of the other methods: {ratios}.")
        fe = ds["forecast_error"].sel(sample=sample).values
        con.print(
            "Forecast error of free runs from the posterior (1-5 s): "
            + ", ".join(f"{v:.0f} %" for v in fe)
            + "."
        )
    else:
        con.print(samples_table(ds))
    if ds.attrs["protocol"] == "truth":
        con.print(f"[yellow]Note: {ds.attrs['protocol_note']}.[/yellow]")
    if outcome.served:
        con.print(
            f"served from the job store (computed in {outcome.prov['served_from']}); "
            "resume=false recomputes."
        )
    if save:
        con.print(f"result: {job_dir / 'result.nc'}")
    con.print(f"done in {wall:.1f} s")
    return 0


@hydra.main(config_path=_conf_dir(), config_name="config", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> int:
    from hydra.core.hydra_config import HydraConfig
    from hydra.types import RunMode

    try:
        return run(cfg)
    except WorkbenchError as exc:
        if HydraConfig.get().mode == RunMode.MULTIRUN:  # the other jobs go on
            log.error(f"job failed: {exc}")
            return 2
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


def _one_sentence(exc: BaseException) -> str:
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


def main() -> int:
    """Console-script entry point (``workbench``), same as ``python -m workbench``.

    Hydra's composition errors (unknown group option, unknown key, bad override syntax)
    become one sentence on stderr and exit code 2, like every other bad input
    (``WORKBENCH_DEBUG=1`` shows the traceback). After a multirun the exit code reflects the
    failed jobs (2: bad input, 1: other failures).
    """
    from hydra.errors import HydraException
    from omegaconf.errors import OmegaConfBaseException

    from workbench import hydra_callbacks

    os.environ["WORKBENCH_LAUNCH_ID"] = secrets.token_hex(3)  # per launch; workers inherit it
    debug = bool(os.environ.get("WORKBENCH_DEBUG"))
    os.environ["HYDRA_FULL_ERROR"] = "1"  # let composition errors reach us (below)
    try:
        _hydra_main()
    except (HydraException, OmegaConfBaseException) as exc:
        if debug:
            raise
        print(f"error: {_one_sentence(exc)}", file=sys.stderr)
        return 2
    failed = hydra_callbacks.LAST_SWEEP.get("failed_kinds")
    if failed:
        return 2 if set(failed) == {"user"} else 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
