"""``python -m workbench``: the Hydra entry point of one experiment.

The default job is the paper's headline experiment: sample S5 (DLC2) on the built-in
simulator, W-DMD rank 6 with L = 100, ASTKF (with KF, STF, Sage–Husa and RTS alongside), the
causal measurement protocol, sigma = 0.5 sensor noise. It prints a table like the paper's
Table 4 (per variable and overall: Measure / DMD prior / Kalman RMSE, Kalman/Measure, and the
paper's S6 numbers beside) and writes the result dataset into the run directory. Hydra stops
here: the configuration becomes plain dataclasses and the numerical layers never see a
``DictConfig``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import hydra
from omegaconf import DictConfig, OmegaConf

from workbench.errors import ConfigError, WorkbenchError


def _conf_dir() -> str:
    """Absolute path of the packaged ``conf/`` (wheel) or the repository's ``conf/`` (editable)."""
    here = Path(__file__).resolve().parent
    for cand in (here / "conf", here.parent / "conf"):
        if (cand / "config.yaml").exists():
            return str(cand)
    raise RuntimeError("workbench configuration folder 'conf' not found next to the package")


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


def estimation_config_from_cfg(cfg: DictConfig):
    """The :class:`~workbench.estimate.EstimationConfig` of the model/filter/protocol groups."""
    from workbench.estimate import EstimationConfig
    from workbench.filters.kalman import preset
    from workbench.models.windowed import WindowConfig

    m, f = cfg.model, cfg.filter
    window = WindowConfig(
        length=int(m.window),
        step=int(m.step),
        rank=int(m.rank),
        method=str(m.method),
        ridge=float(m.ridge),
        p=None if m.p is None else int(m.p),
        refresh=str(m.refresh),
        every_n=int(m.every_n),
        source=str(cfg.protocol.identify_on),
        iv_lags=int(m.get("iv_lags", 2)),
        tlsq_rank=None if m.get("tlsq_rank") is None else int(m.tlsq_rank),
        kinematic=bool(m.get("kinematic", False)),
        stabilize=None if m.get("stabilize") is None else float(m.stabilize),
        input_lags=tuple(int(v) for v in m.get("input_lags", [0])),
    )
    shared = {
        k: f[k]
        for k in (
            "rho",
            "beta",
            "lambda_max",
            "alpha",
            "weight",
            "q_form",
            "adapt_r",
            "psd_estimators",
            "eps",
            "threshold_k",
            "horizon_s",
            "average_s",
            "calibration_s",
        )
    }
    shared = {
        k: (float(v) if isinstance(v, float | int) and not isinstance(v, bool) else v)
        for k, v in shared.items()
    }
    variants = tuple(preset(str(name), **shared) for name in f.variants)
    return EstimationConfig(
        window=window,
        filters=variants,
        primary=str(f.primary),
        protocol=str(cfg.protocol.identify_on),
        smoother=bool(f.smoother),
        history_s=max(float(cfg.case.history_s), float(m.get("min_history_s", 0.0))),
        coordinates=str(f.get("coordinates", "full")),
    )


def results_table(ds) -> object:
    """The Table-4-like rich table of one sample's result."""
    from rich.table import Table

    from workbench.reference import paper

    t4 = paper()["table4"]
    prim = ds.attrs["primary_filter"]
    sample = str(ds["sample"].values[0])
    r = ds["rmse"].sel(sample=sample)
    tab = Table(
        title=f"{sample} ({str(ds['dlc'].values[0])}): RMSE in normalized units - "
        f"{ds.attrs['protocol']} protocol, rank {ds.attrs['rank']}, "
        f"L = {ds.attrs['window']}, {prim}"
    )
    for col in (
        "variable",
        "Measure",
        "DMD prior",
        "Kalman",
        "Kalman/Measure",
        "paper S6 Measure",
        "paper DMD",
        "paper Kalman",
    ):
        tab.add_column(col, justify="left" if col == "variable" else "right")
    for v in t4["order"]:
        pr = t4["rows"][v]
        meas, dmd, kal = (
            float(r.sel(estimator=mm, variable=v)) for mm in ("measure", "dmd_prior", prim)
        )
        tab.add_row(
            v,
            f"{meas:.4f}",
            f"{dmd:.4f}",
            f"{kal:.4f}",
            f"{kal / meas:.3f}",
            f"{pr['measure']:.4f}",
            f"{pr['dmd']:.4f}",
            f"{pr['kalman']:.4f}",
        )
    o = ds["rmse_overall"].sel(sample=sample)
    pr = t4["rows"]["Overall"]
    for group, label in (("displacements", "Overall (8)"), ("all", "Overall (16)")):
        meas, dmd, kal = (
            float(o.sel(estimator=mm, group=group)) for mm in ("measure", "dmd_prior", prim)
        )
        paper_cols = (
            (f"{pr['measure']:.4f}", f"{pr['dmd']:.4f}", f"{pr['kalman']:.4f}")
            if group == "displacements"
            else ("", "", "")
        )
        tab.add_row(
            label,
            f"{meas:.4f}",
            f"{dmd:.4f}",
            f"{kal:.4f}",
            f"{kal / meas:.3f}",
            *paper_cols,
            style="bold",
        )
    return tab


def run(cfg: DictConfig) -> int:
    """Run one experiment: estimate the configured sample, print the table, save the result."""
    import logging

    from workbench.cli import console
    from workbench.data.cache import write_netcdf_atomic
    from workbench.estimate import estimate

    log = logging.getLogger("workbench")
    t0 = time.perf_counter()
    est_cfg = estimation_config_from_cfg(cfg)
    ds = estimate(
        cfg.case.sample,
        est_cfg,
        source=source_from_cfg(cfg.data),
        sensors=sensors_from_cfg(cfg.sensors),
        progress=log.info,
    )
    con = console()
    con.print(results_table(ds))
    sample = str(ds["sample"].values[0])
    others = [
        m
        for m in ("kf", "stf", "sage_husa", "astkf", "rts", "physics_kf")
        if m in ds["estimator"].values and m != ds.attrs["primary_filter"]
    ]
    ratios = ", ".join(
        f"{m} {float(ds['ratio_to_measure'].sel(sample=sample, estimator=m)):.3f}" for m in others
    )
    con.print(f"Kalman/Measure of the other methods: {ratios}.")
    if ds.attrs["protocol"] == "truth":
        con.print(f"[yellow]Note: {ds.attrs['protocol_note']}.[/yellow]")
    fe = ds["forecast_error"].sel(sample=sample).values
    con.print(
        "Forecast error of free runs from the posterior (1-5 s): "
        + ", ".join(f"{v:.0f} %" for v in fe)
        + "."
    )
    if cfg.get("save", True):
        from hydra.core.hydra_config import HydraConfig

        out_dir = Path(HydraConfig.get().runtime.output_dir)
        path = out_dir / "estimate.nc"
        ds.attrs["config"] = OmegaConf.to_yaml(cfg)
        write_netcdf_atomic(ds, path)
        con.print(f"result: {path}")
    con.print(f"done in {time.perf_counter() - t0:.1f} s")
    return 0


@hydra.main(config_path=_conf_dir(), config_name="config", version_base="1.3")
def _hydra_main(cfg: DictConfig) -> None:
    try:
        run(cfg)
    except WorkbenchError as exc:
        print(f"error: {exc}", file=sys.stderr)
        sys.exit(2)


def main() -> None:
    """Console-script entry point (``workbench``), same as ``python -m workbench``."""
    _hydra_main()


if __name__ == "__main__":
    main()
