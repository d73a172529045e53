"""The paper's rank study over its own window: W-DMD + ASTKF at ranks 3, 4, 6 (Figs. 18-19; C9).

The paper runs the W-DMD ASTKF on DLC2 over 1600-1700 s (a 100-step window sliding by one
step: 3900 matrices) at ranks 3, 4 and 6 and draws the estimates (Fig. 18) and their errors
(Fig. 19). That window is no sample of the 32-sample matrix, so the estimation sweep cannot draw
it; :func:`rank_window` runs the estimation experiment (:func:`workbench.estimate.estimate`) on
the window sample ``DLC2@1600-1700`` with the job's settings, one run per rank and noise seed,
and keeps the series of the first seed and the overall RMSE of every run. It is part of the
paper analysis (``+point=figures``): stored in ``analysis.nc`` as the ``rw_*`` variables.

Protocol: the job's (by default the measurement protocol, sigma = 0.5 normalized on every
state); only the rank and the sensor-noise seed vary. The seeds are the window's default seed
(10000 + its number) plus 0, 1, ...; the RMSE interval over seeds is the noise part of C9's
uncertainty, beside the interval over the matrix's samples.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import xarray as xr

from workbench.baselines.settings import BaselineSettings
from workbench.data.cases import get_sample
from workbench.data.schema import DISPLACEMENTS
from workbench.data.sensors import SensorModel
from workbench.errors import ConfigError

#: The window of Figs. 18-19 (DLC2, 1600-1700 s) and its ranks.
WINDOW = "DLC2@1600-1700"
RANKS = (3, 4, 6)


def _job_config(cfg, rank: int, seconds: float):
    """The estimation settings of one run: the job's, at ``rank``, over the whole window."""
    return dataclasses.replace(
        cfg,
        model=dataclasses.replace(cfg.model, rank=rank),
        filters=tuple(f for f in cfg.filters if f.name == cfg.primary),
        segment_s=seconds,
        baseline=BaselineSettings.none(),
        smoother=False,
        diagnostics=False,
        keep_series=True,
    )


def rank_window(
    config=None,
    *,
    source=None,
    sensors: SensorModel | None = None,
    window: str = WINDOW,
    ranks: tuple[int, ...] = RANKS,
    seeds: int = 5,
    progress=None,
) -> xr.Dataset:
    """W-DMD + primary filter on one window at several ranks and noise seeds (Figs. 18-19).

    Parameters
    ----------
    config : EstimationConfig, optional
        The job's settings (default: the paper's); rank, segment and baselines are set here.
    source : BuiltinSource or OpenFASTSource, optional
        Where the record comes from.
    sensors : SensorModel, optional
        The sensor model (default: the paper's); its seed is the base of the seeds.
    window : str
        The window sample, ``GROUP@T0-T1`` (default the paper's DLC2 1600-1700 s).
    ranks : tuple of int
        W-DMD ranks.
    seeds : int
        Noise realisations per rank (>= 1; 2 or more give an interval).
    progress : callable, optional
        ``progress(message)``.

    Returns
    -------
    xarray.Dataset
        ``rw_truth``/``rw_meas(t_rw, channel)`` (first seed), ``rw_est``/``rw_std(rw_rank,
        t_rw, channel)`` the primary's estimate and posterior sd (first seed), physical units;
        ``rw_rmse(rw_rank, rw_seed, rw_estimator)`` the overall displacement RMSE (scaled
        units, the results' ``rmse_overall``) of the measurement, the DMD prior and the
        primary; ``rw_rmse_channel(rw_rank, rw_seed, channel)`` the primary's RMSE in physical
        units.
    """
    from workbench.estimate import EstimationConfig, estimate

    if not (isinstance(seeds, int) and seeds >= 1):
        raise ConfigError(f"rank-window seeds must be a positive integer, got {seeds!r}.")
    cfg = config or EstimationConfig()
    sensors = sensors or SensorModel()
    smp = get_sample(window)
    base = sensors.seed if sensors.seed is not None else 10000 + smp.index
    seed_values = [base + k for k in range(seeds)]
    say = progress or (lambda _msg: None)
    prim = cfg.primary
    ests = ["measure", "dmd_prior", prim]
    ch = list(DISPLACEMENTS)
    rmse = np.full((len(ranks), seeds, len(ests)), np.nan)
    rmse_ch = np.full((len(ranks), seeds, len(ch)), np.nan)
    series: dict[int, xr.Dataset] = {}
    for i, r in enumerate(ranks):
        job = _job_config(cfg, r, smp.t_end - smp.t_start)
        for k, seed in enumerate(seed_values):
            say(f"{window}: rank {r}, noise seed {seed} ({k + 1}/{seeds})")
            ds = estimate(
                smp.sample, job, source=source, sensors=dataclasses.replace(sensors, seed=seed)
            ).isel(sample=0)
            rmse[i, k] = ds["rmse_overall"].sel(estimator=ests, group="displacements").values
            rmse_ch[i, k] = ds["rmse_physical"].sel(estimator=prim, variable=ch).values
            if k == 0:
                series[r] = ds
    return _dataset(series, rmse, rmse_ch, ranks, seed_values, ests, smp, prim)


def _physical(ds: xr.Dataset, name: str, estimator: str | None = None) -> np.ndarray:
    ch = list(DISPLACEMENTS)
    v = ds[name] if estimator is None else ds[name].sel(estimator=estimator)
    v = v.sel(variable=ch).transpose("step", "variable").values
    if name == "estimate_std":
        return v * ds["scale_std"].sel(variable=ch).values
    return v * ds["scale_std"].sel(variable=ch).values + ds["scale_mean"].sel(variable=ch).values


def _dataset(series, rmse, rmse_ch, ranks, seed_values, ests, smp, prim) -> xr.Dataset:
    first = series[ranks[0]]
    phys = ("t_rw", "channel")
    est = np.stack([_physical(series[r], "estimate", prim) for r in ranks])
    std = np.stack([_physical(series[r], "estimate_std", prim) for r in ranks])
    out = xr.Dataset(
        {
            "rw_truth": (phys, _physical(first, "truth")),
            "rw_meas": (phys, _physical(first, "estimate", "measure")),
            "rw_est": (("rw_rank", *phys), est),
            "rw_std": (("rw_rank", *phys), std),
            "rw_rmse": (("rw_rank", "rw_seed", "rw_estimator"), rmse),
            "rw_rmse_channel": (("rw_rank", "rw_seed", "channel"), rmse_ch),
        },
        coords={
            "t_rw": first["time"].values,
            "channel": list(DISPLACEMENTS),
            "rw_rank": list(ranks),
            "rw_seed": seed_values,
            "rw_estimator": ests,
        },
    )
    for name in ("rw_truth", "rw_meas", "rw_est", "rw_std", "rw_rmse_channel"):
        out[name].attrs["units"] = "see channel_units"
    out["rw_rmse"].attrs.update(units="1", long_name="overall displacement RMSE, scaled units")
    out["t_rw"].attrs.update(units="s", long_name="simulation time")
    out.attrs.update(
        rw_sample=smp.sample,
        rw_group=smp.dlc,
        rw_start_s=float(smp.t_start),
        rw_end_s=float(smp.t_end),
        rw_primary=prim,
        rw_protocol=str(first.attrs.get("protocol", "")),
    )
    return out
