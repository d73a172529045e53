"""The result schema of one experiment: labelled, self-describing ``xarray.Dataset``.

Dimensions ``sample``, ``estimator``, ``variable`` (16 states), ``step`` (segment steps),
``horizon``, ``group``, ``input``; CF attributes (``units``, ``long_name``) on every variable;
every setting in the attributes (JSON).
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.data import DT, STATES, get_sample
from workbench.data.schema import INPUTS, units
from workbench.estimate.config import OPTIMISTIC
from workbench.estimate.diagnostics import DIAGNOSTICS, chi2_band
from workbench.estimate.scores import DEL_CHANNELS, GROUPS, Scores
from workbench.metrics import BANDS, LOG_BAND, WOHLER_M

SCALED = {"units": "1", "scaling": "per-channel z-score of the noisy segment measurements"}


@dataclass
class Outcome:
    """Everything an experiment computed, before it becomes a dataset.

    Attributes
    ----------
    batch : Batch
        The samples and runs (:class:`workbench.estimate.core.Batch`).
    methods : list of str
        Estimator names.
    truth, est : numpy.ndarray
        (S, T, 16) truth and (S, M, T, 16) estimates over the segment, scaled.
    scores : Scores
        RMSE and the rest.
    fskill : numpy.ndarray
        (S, H) forecast skill of the primary.
    diags : dict of numpy.ndarray
        (S, M) filter statistics.
    freq : numpy.ndarray
        (S, 3) heave frequency check.
    res : FilterResult
        The filter runs (refresh flags).
    moved : numpy.ndarray
        (S,) eigenvalues moved by the stabilisation.
    sd : numpy.ndarray
        (S, M, T, 16) posterior standard deviations, scaled (NaN: the estimator has none).
    coverage : dict of numpy.ndarray
        ``variable`` (S, M, 16) and ``overall`` (S, M, 3): +-2 sigma coverage.
    """

    batch: object
    methods: list
    truth: np.ndarray
    est: np.ndarray
    scores: Scores
    fskill: np.ndarray
    diags: dict
    freq: np.ndarray
    res: object
    moved: np.ndarray = field(default_factory=lambda: np.zeros(0, int))
    sd: np.ndarray | None = None
    coverage: dict | None = None


def to_dataset(out: Outcome, cfg) -> xr.Dataset:
    """The result dataset of an experiment.

    Parameters
    ----------
    out : Outcome
        What the experiment computed.
    cfg : EstimationConfig
        Its settings.

    Returns
    -------
    xarray.Dataset
    """
    preps = out.batch.preps
    ids = [p.sample for p in preps]
    coords = _coords(out, cfg, ids)
    dv = _variables(out, cfg)
    if cfg.keep_series is not False:
        _series(dv, coords, out, cfg, ids)
    ds = xr.Dataset(dv, coords=coords)
    ds.attrs.update(_attrs(out, cfg))
    return ds


def _coords(out: Outcome, cfg, ids: list[str]) -> dict:
    methods = out.methods
    var_units = [units(v) for v in STATES]
    coords = {
        "sample": ("sample", ids),
        "estimator": (
            "estimator",
            methods,
            {
                "long_name": "estimator: the raw measurement, dmd_prior (the prior of the "
                f"primary filter, {cfg.primary}), the filter variants, each variant's prior "
                "(<name>_prior), the RTS smoother of the primary, the physics baseline"
            },
        ),
        "variable": ("variable", list(STATES), {"long_name": "state variable"}),
        "variable_units": ("variable", var_units, {"long_name": "physical unit of the variable"}),
        "group": (
            "group",
            list(GROUPS),
            {
                "long_name": "channels of an overall RMSE: the 8 displacement channels, all 16 "
                "states, the measured displacement channels (Kalman/Measure)"
            },
        ),
        "band": (
            "band",
            list(BANDS),
            {"long_name": "frequency band: platform resonances, wave frequency, above"},
        ),
        "band_lo": ("band", [lo for lo, _ in BANDS.values()], {"units": "Hz"}),
        "band_hi": ("band", [hi for _, hi in BANDS.values()], {"units": "Hz"}),
        "input": ("input", list(INPUTS), {"long_name": "model input"}),
        "input_units": ("input", [units(v) for v in INPUTS], {"long_name": "unit of the input"}),
        "horizon": (
            "horizon",
            np.asarray(cfg.horizons_s, float),
            {"units": "s", "long_name": "forecast horizon"},
        ),
        "dlc": (
            "sample",
            [get_sample(s).dlc for s in ids],
            {"long_name": "load case (DLC) or group of your own runs (the file)"},
        ),
        "segment": ("sample", [get_sample(s).segment for s in ids]),
        "segment_start_s": (
            "sample",
            [get_sample(s).t_start for s in ids],
            {"units": "s", "long_name": "start of the sample's window in its record"},
        ),
        "segment_end_s": (
            "sample",
            [get_sample(s).t_end for s in ids],
            {"units": "s", "long_name": "end of the sample's window in its record"},
        ),
    }
    return coords


def _variables(out: Outcome, cfg) -> dict:
    """The data variables of the scores and checks (the series are added by :func:`_series`)."""
    dv = {
        **_score_variables(out.scores, out.fskill, cfg),
        **_scaling_variables(out.batch.preps),
        **_frequency_variables(out),
    }
    dv.update(_spectral_variables(out.scores, out.truth.shape[1] * DT))
    if out.coverage is not None:
        dv.update(_coverage_variables(out.coverage))
    dv.update(_diagnostic_variables(out))
    return dv


def _score_variables(sc: Scores, fskill: np.ndarray, cfg) -> dict:
    """RMSE per state, in physical units and per group, error shares, ratio, forecast error."""
    return {
        "rmse": (
            ("sample", "estimator", "variable"),
            sc.rmse,
            {**SCALED, "long_name": "RMSE per state (normalized units)"},
        ),
        "rmse_physical": (
            ("sample", "estimator", "variable"),
            sc.rmse_physical,
            {"units": "see variable_units", "long_name": "RMSE per state in physical units"},
        ),
        "rmse_overall": (
            ("sample", "estimator", "group"),
            sc.overall,
            {**SCALED, "long_name": "overall RMSE over the channels of the group"},
        ),
        "error_share": (
            ("sample", "estimator", "variable"),
            sc.shares,
            {"units": "1", "long_name": "squared-error share over the 8 displacement channels"},
        ),
        "ratio_to_measure": (
            ("sample", "estimator"),
            sc.ratio,
            {
                "units": "1",
                "long_name": "overall RMSE over the measured displacement channels / that of "
                "the raw measurement (NaN where the measurement is exact: noise-free)",
            },
        ),
        "forecast_error": (
            ("sample", "horizon"),
            fskill,
            {
                "units": "percent",
                "long_name": f"relative forecast error of "
                f"free runs from the {cfg.primary} posterior, with the model in "
                "force",
            },
        ),
    }


def _scaling_variables(preps: list) -> dict:
    """The per-sample scaler and input statistics."""
    return {
        "scale_mean": (
            ("sample", "variable"),
            np.stack([p.mean for p in preps]),
            {"units": "see variable_units", "long_name": "scaler mean"},
        ),
        "scale_std": (
            ("sample", "variable"),
            np.stack([p.std for p in preps]),
            {"units": "see variable_units", "long_name": "scaler standard deviation"},
        ),
        "input_mean": (
            ("sample", "input"),
            np.stack([p.input_mean for p in preps]),
            {"units": "see input_units", "long_name": "mean of the input over the segment"},
        ),
        "input_std": (
            ("sample", "input"),
            np.stack([p.input_std for p in preps]),
            {"units": "see input_units", "long_name": "std of the input over the segment"},
        ),
    }


def _frequency_variables(out: Outcome) -> dict:
    """The stabilised eigenvalues and the heave frequency check."""
    return {
        "stabilized_eigs": (
            ("sample",),
            out.moved,
            {
                "units": "1",
                "long_name": "eigenvalues pulled inside the stability radius over all "
                "identified windows (model.stabilize)",
            },
        ),
        "freq_dmd": (
            ("sample",),
            out.freq[:, 0],
            {"units": "rad/s", "long_name": "dominant DMD frequency of heave (segment, full rank)"},
        ),
        "freq_fft": (
            ("sample",),
            out.freq[:, 1],
            {"units": "rad/s", "long_name": "FFT peak of heave"},
        ),
        "freq_welch": (
            ("sample",),
            out.freq[:, 2],
            {"units": "rad/s", "long_name": "Welch peak of heave"},
        ),
    }


def _coverage_variables(coverage: dict) -> dict:
    """The +-2 sigma coverage per state and per group."""
    return {
        "coverage_2sigma": (
            ("sample", "estimator", "variable"),
            coverage["variable"],
            {
                "units": "1",
                "long_name": "fraction of the segment's true values inside the estimate's "
                "+-2 sigma band (0.954 for a consistent filter; NaN: no uncertainty)",
            },
        ),
        "coverage_2sigma_overall": (
            ("sample", "estimator", "group"),
            coverage["overall"],
            {"units": "1", "long_name": "+-2 sigma coverage over the channels of the group"},
        ),
    }


def _diagnostic_variables(out: Outcome) -> dict:
    """The filter statistics, NIS and NEES with their 95 % chi-square band."""
    dv = {}
    for d in DIAGNOSTICS:
        dv[d] = (
            ("sample", "estimator"),
            out.diags[d],
            {"units": "1", "long_name": d.replace("_", " ")},
        )
    n_seg, q = out.truth.shape[1], int(out.batch.measured.sum())
    for d, dof, what in (("nis_mean", q, "measured rows"), ("nees_mean", len(STATES), "states")):
        lo, hi = chi2_band(n_seg * dof)
        dv[d][2].update(
            long_name=f"{d.split('_')[0].upper()} per degree of freedom ({what}), mean over "
            "the segment (1 for a consistent filter)",
            chi2_band_95=[lo, hi],
            chi2_band_note="95 % band of the mean if the steps were independent; "
            "correlated steps widen it",
        )
    return dv


def _spectral_variables(sc: Scores, seconds: float) -> dict:
    """The PSD band errors, RMS log PSD ratio and DEL ratio (:func:`spectral_scores`)."""
    nan_where = "NaN where the estimate is not finite at every step or the channel unmeasured"
    lo, hi = BANDS["low"]
    return {
        "psd_band_error": (
            ("sample", "estimator", "variable", "band"),
            sc.psd_band,
            {
                "units": "1",
                "long_name": "relative error of the band power of the estimate's PSD: "
                "(P_est - P_truth) / P_truth, 8 displacement channels",
                "comment": f"P: band integral of the segment's periodogram (Welch, one Hann "
                f"segment of the whole {seconds:g} s, zero-padded twice): resolution "
                f"{1 / seconds:.3g} Hz, so the low band ({lo:g}-{hi:g} Hz) spans only "
                f"{(hi - lo) * seconds:.1f} independent bins (NaN: none); {nan_where}",
            },
        ),
        "psd_log_error": (
            ("sample", "estimator", "variable"),
            sc.psd_log,
            {
                "units": "1",
                "long_name": f"RMS over {LOG_BAND[0]:g}-{LOG_BAND[1]:g} Hz of "
                "log10(PSD_est / PSD_truth), 8 displacement channels",
                "comment": "dominated by the frequencies where the truth has little power "
                f"(an estimate's noise floor above it counts in decades); {nan_where}",
            },
        ),
        "del_ratio": (
            ("sample", "estimator", "variable"),
            sc.del_ratio,
            {
                "units": "1",
                "long_name": "damage-equivalent load of the estimate / that of the truth "
                f"(rainflow, ASTM E1049; channels {', '.join(DEL_CHANNELS)})",
                "wohler_exponent": WOHLER_M,
                "equivalent_cycles": seconds,
                "comment": "DEL = (sum_i n_i S_i^m / N_eq)^(1/m), full cycles n_i = 1, the "
                "residue's half cycles 0.5, N_eq = the segment's duration in s (1 Hz); "
                f"< 1: the estimate underestimates the fatigue load (smoothing); {nan_where}",
            },
        ),
    }


def _series(dv: dict, coords: dict, out: Outcome, cfg, ids: list[str]) -> None:
    truth, est, preps = out.truth, out.est, out.batch.preps
    if cfg.keep_series is not True:  # series of the listed samples only
        hide = np.array([s_ not in set(cfg.keep_series) for s_ in ids])
        truth = truth.copy()
        truth[hide] = np.nan
        est[hide] = np.nan
    steps = truth.shape[1]
    coords["step"] = ("step", np.arange(steps), {"long_name": "step in the segment"})
    times = np.stack([p.ds["time"].values[p.seg] for p in preps])
    dv["time"] = (("sample", "step"), times, {"units": "s", "long_name": "simulation time"})
    dv["truth"] = (("sample", "step", "variable"), truth, {**SCALED, "long_name": "true state"})
    refr = np.zeros((len(ids), len(out.methods), steps), "int8")
    refr[out.batch.sample, 2 + out.batch.variant] = out.res.refreshed
    dv["refreshed"] = (
        ("sample", "estimator", "step"),
        refr,
        {"units": "1", "long_name": "1 where a newly identified model took over at the step"},
    )
    dv["estimate"] = (
        ("sample", "estimator", "step", "variable"),
        est,
        {**SCALED, "long_name": "estimate of the state"},
    )
    _consistency_series(dv, out, steps, hide if cfg.keep_series is not True else None)
    if out.sd is not None:
        sd = out.sd  # scaled in place to physical units: the outcome's copy is not used again
        sd *= np.stack([p.std for p in preps]).astype(np.float32)[:, None, None, :]
        if cfg.keep_series is not True:
            sd[hide] = np.nan
        dv["estimate_std"] = (
            ("sample", "estimator", "step", "variable"),
            sd,
            {
                "units": "see variable_units",
                "long_name": "posterior standard deviation of the estimate, physical units "
                "(the estimator's own; NaN where it has none)",
            },
        )


def _consistency_series(dv: dict, out: Outcome, steps: int, hide) -> None:
    """NIS and NEES per degree of freedom at every segment step, per filter variant."""
    res, b = out.res, out.batch
    for name, per_dof, what in (
        ("nis", res.nis / np.maximum(res.n_obs, 1), "NIS per measured row"),
        ("nees", res.nees / len(STATES), "NEES per state (the truth is used for scoring only)"),
    ):
        a = np.full((len(b.preps), len(out.methods), steps), np.nan, np.float32)
        a[b.sample, 2 + b.variant] = per_dof
        if hide is not None:
            a[hide] = np.nan
        dv[name] = (
            ("sample", "estimator", "step"),
            a,
            {"units": "1", "long_name": f"{what} at each step (1 on average if consistent)"},
        )


def _attrs(out: Outcome, cfg) -> dict:
    preps = out.batch.preps
    settings = cfg.to_dict()
    return {
        "title": "W-DMD + Kalman state estimation",
        "Conventions": "CF-1.10",
        "protocol": cfg.protocol,
        "protocol_note": OPTIMISTIC
        if cfg.protocol == "truth"
        else {
            "measurement": "causal: identified on the noisy measurements",
            "estimate": "causal: identified on the filter's own posteriors",
            "offline": f"causal: one fixed model identified on the clean states of the "
            f"{cfg.offline_train_s:g} s of record before the filtered stretch (commissioning "
            "with full instrumentation), then deployed with the given sensor layout",
        }[cfg.protocol],
        "primary_filter": cfg.primary,
        "rank": cfg.model.rank,
        "window": cfg.model.window,
        "dmdc_method": cfg.model.method,
        "refresh": cfg.model.refresh,
        "alpha": float(dict((f.name, f.alpha) for f in cfg.filters)[cfg.primary]),
        "settings": json.dumps(settings, default=str),
        "sensor_model": preps[0].ds.attrs.get("sensor_model", ""),
        "source": preps[0].ds.attrs.get("source", ""),
        "catalogue": _catalogue_name(),
        "generator_version": str(
            preps[0].ds.attrs.get("generator_version", preps[0].ds.attrs.get("generator", ""))
        ),
        "noise_seeds": json.dumps({p.sample: int(p.ds.attrs["noise_seed"]) for p in preps}),
        "record_seeds": json.dumps(
            {
                p.sample: {
                    k: int(p.ds.attrs[k]) for k in ("wave_seed", "wind_seed") if k in p.ds.attrs
                }
                for p in preps
            }
        ),
        "diverged": json.dumps(out.scores.diverged),
        "workbench_version": __version__,
        "dt": DT,
        "start_step": out.batch.start,
        "segment_start_step": out.batch.seg_start,
    }


def _catalogue_name() -> str:
    """``paper`` (the paper's 32-sample matrix) or the folder of your own runs."""
    from workbench.data.cases import active_catalogue

    return active_catalogue().name
