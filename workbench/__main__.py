"""``python -m workbench``: the Hydra entry point of one experiment.

Until the estimator exists this runs the default load case (sample S5 of DLC2 on the built-in
simulator) and prints its statistics. Hydra stops here: the configuration is turned into plain
dataclasses and the numerical layers never see a ``DictConfig``.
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


def run(cfg: DictConfig) -> int:
    """Run the default job: load the configured sample and print its statistics."""
    from rich.table import Table

    from workbench.cli import console
    from workbench.data import STATES, load_sample

    t0 = time.perf_counter()
    ds = load_sample(
        cfg.case.sample,
        source=source_from_cfg(cfg.data),
        sensors=sensors_from_cfg(cfg.sensors),
        history_s=float(cfg.case.history_s),
    )
    seg = ds.isel(time=ds["in_segment"].values.astype(bool))
    con = console()
    tab = Table(
        title=f"{ds.attrs['sample']} ({ds.attrs['dlc']}, segment {ds.attrs['segment']}, "
        f"{ds.attrs['segment_start_s']:.0f}-{ds.attrs['segment_end_s']:.0f} s) - "
        f"source: {ds.attrs['source']}"
    )
    for col in ("variable", "unit", "mean", "std", "min", "max", "noise std"):
        tab.add_column(col, justify="left" if col in ("variable", "unit") else "right")
    for name in list(STATES) + ["Wave1Elev", "Wind1VelX"]:
        v = seg[name]
        meas = f"{name}_meas"
        noise = f"{float(seg[meas].attrs['noise_std']):.4g}" if meas in seg else "-"
        tab.add_row(
            name,
            v.attrs["units"],
            f"{float(v.mean()):.4g}",
            f"{float(v.std()):.4g}",
            f"{float(v.min()):.4g}",
            f"{float(v.max()):.4g}",
            noise,
        )
    con.print(tab)
    con.print(
        f"generator {ds.attrs.get('generator_version', ds.attrs.get('generator'))}; "
        f"noise seed {ds.attrs['noise_seed']}; {time.perf_counter() - t0:.1f} s"
    )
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
