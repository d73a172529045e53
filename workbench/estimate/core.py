"""One estimation experiment: samples -> model source -> filters -> scores (a composition).

:func:`estimate` is a pure function of its inputs (samples, :class:`EstimationConfig`, data
source, sensor model): it prepares the samples (:mod:`workbench.data.prepared`), builds the
W-DMD model source (:mod:`workbench.models.windowed_source`) under the protocol, runs every
filter variant in one batch over all samples (:mod:`workbench.filters.engine`), smooths the
primary (RTS), adds the physics and naive baselines, scores everything (:mod:`.scores`) and
returns one ``xarray.Dataset`` (:mod:`.schema`). No Hydra, no files, no module-global state.

Initial conditions (recorded on the result): the filters start when the first full window
exists (``window`` snapshots into the history), with x^ = y, P0 = R0 on the measured states
(1 elsewhere), Q0 = covariance of the first model's one-step residuals on its window (minus the
sensor-noise part under the measurement protocol), R0 = the known sensor noise in scaled
units; the threshold policy calibrates on the history before the segment; metrics cover the
analysis segment only.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np
import xarray as xr

from workbench.baselines.naive import NAIVE, naive_estimates
from workbench.data import DT, STATES, BuiltinSource, OpenFASTSource, SensorModel, get_sample
from workbench.data.prepared import (
    Prepared,
    embed,
    fill_gaps,
    full_noise,
    lagged,
    prepare,
    scale_inputs,
)
from workbench.data.schema import input_matrix, state_matrix
from workbench.errors import ConfigError, DataError
from workbench.estimate.config import EstimationConfig
from workbench.estimate.diagnostics import diagnostics, forecast_errors, frequencies
from workbench.estimate.physics import PhysicsColumns
from workbench.estimate.schema import Outcome, to_dataset
from workbench.estimate.scores import coverage, score
from workbench.filters import rts_smooth, run_filters
from workbench.filters.astkf import project_psd
from workbench.filters.init import residual_q0
from workbench.models.dmdc import DMDcModel
from workbench.models.source import FixedModel, ModelSource
from workbench.models.windowed_source import OnlineWindowedSource, WindowedSource, fit_window

#: Baseline columns beside the filters, in result order (those computed for every sample).
BASELINES = ("physics_kf", "physics_oracle", *NAIVE)


@dataclass
class Batch:
    """The runs of one experiment: every filter variant on every sample.

    Attributes
    ----------
    preps : list of Prepared
        The samples.
    sample, variant : numpy.ndarray
        (B,) sample and variant index of each run.
    measured : numpy.ndarray
        (16,) bool, measured states.
    h : numpy.ndarray
        (q, 16 d) observation matrix of the (embedded) state.
    start, seg_start : int
        First step with a prior; first step of the analysis segment.
    id_data, inputs : numpy.ndarray
        (S, T, 16 d) identification data and (S, T, m) model inputs (under the offline
        protocol ``id_data`` holds the zero-filled measurements and is not identified from).
    train : list of (numpy.ndarray, numpy.ndarray), optional
        Offline protocol: per sample the scaled clean states (T_train, 16 d) and inputs
        (T_train, m) of the training stretch.
    """

    preps: list[Prepared]
    sample: np.ndarray
    variant: np.ndarray
    measured: np.ndarray
    h: np.ndarray
    start: int
    seg_start: int
    id_data: np.ndarray
    inputs: np.ndarray
    train: list | None = None


def estimate(
    samples: str | list[str],
    config: EstimationConfig | None = None,
    *,
    source: BuiltinSource | OpenFASTSource | None = None,
    sensors: SensorModel | None = None,
    progress=None,
    physics_cache: PhysicsColumns | None = None,
) -> xr.Dataset:
    """Run the estimation experiment on one sample or a list (batched).

    Parameters
    ----------
    samples : str or list of str
        Sample ids (``"S5"``, ...).
    config : EstimationConfig, optional
        Settings (default: rank 6, L = 100, the four filters with ASTKF primary, RTS,
        measurement protocol).
    source : BuiltinSource or OpenFASTSource, optional
        Data source (default: the built-in simulator).
    sensors : SensorModel, optional
        Sensor model (default: sigma = 0.5 normalized, every state measured).
    progress : callable, optional
        ``progress(message)`` called as the work advances (e.g. a log function).
    physics_cache : PhysicsColumns, optional
        The physics baselines with their caches, for callers that repeat samples (sweeps,
        studies); default: a fresh one.

    Returns
    -------
    xarray.Dataset
        Dimensions ``sample``, ``estimator`` (measure, dmd_prior — the primary's prior —, the
        filter variants and their priors ``<name>_prior``, rts, physics_kf), ``variable``
        (16 states), ``step`` (segment steps), ``horizon``, ``group``; estimates (scaled
        units), RMSE (scaled and physical), overall RMSE, error shares, ratio to the
        measurement, forecast skill, filter diagnostics, frequency check; every setting in
        the attributes.
    """
    cfg = config or EstimationConfig()
    sensors = sensors or SensorModel()
    say = progress or (lambda _msg: None)
    ids = _sample_ids(samples, cfg, sensors)
    cfg = _physics_where_it_applies(cfg, ids, say)
    batch, phys = prepare_batch(ids, cfg, source, sensors, say, physics_cache)
    for p in batch.preps:  # the scaled arrays hold the data: keep the time axis and attributes
        p.ds = p.ds[["in_segment"]]
    say(
        f"identifying W-DMD models ({cfg.protocol} protocol, rank {cfg.model.rank}, "
        f"L = {cfg.model.window})"
    )
    src = _model_source(batch, cfg)
    x0, p0, q0, r0, h_run = _initial(batch, cfg, src)
    prim = batch.variant == [f.name for f in cfg.filters].index(cfg.primary)
    say(f"filtering {len(ids)} sample(s) x {len(cfg.filters)} variant(s)")
    starts = forecast_starts(batch, cfg)
    res = run_filters(
        np.stack([p.ys[:, batch.measured] for p in batch.preps]),
        batch.inputs,
        h_run,
        [cfg.filters[f] for f in batch.variant],
        src,
        x0=x0,
        p0=p0,
        q0=q0,
        r0=r0,
        start=batch.start,
        dt=DT,
        refresh=cfg.refresh,
        calibration_end=batch.seg_start,
        rows=batch.sample,
        first=batch.seg_start,
        store_cov=prim & cfg.smoother,
        store_models=prim & cfg.diagnostics,
        model_steps=starts + 1,
        truth=np.stack([p.xs for p in batch.preps]) if cfg.diagnostics else None,
    )
    return assemble(batch, cfg, res, phys, moved=getattr(src, "moved", None))


def assemble(batch: Batch, cfg: EstimationConfig, res, phys=None, moved=None) -> xr.Dataset:
    """The result dataset of filter runs over a batch (the batch path, or a live replay).

    Parameters
    ----------
    batch : Batch
        Samples and runs (:func:`prepare_batch`).
    cfg : EstimationConfig
        Settings.
    res : FilterResult
        The runs, recorded from the segment start (``first = batch.seg_start``); the
        primary's full-state models at the forecast starts + 1 for the forecast skill.
    phys : list of dict, optional
        Physics columns per sample (name -> estimates).
    moved : numpy.ndarray, optional
        Eigenvalues moved by the stabilisation, per sample.

    Returns
    -------
    xarray.Dataset
    """
    prim = batch.variant == [f.name for f in cfg.filters].index(cfg.primary)
    out = _outcome(batch, cfg, res, phys or [], prim, forecast_starts(batch, cfg))
    n_s = len(batch.preps)
    out.moved = np.zeros(n_s, int) if moved is None else np.asarray(moved)[:n_s]
    return to_dataset(out, cfg)


def _sample_ids(samples, cfg: EstimationConfig, sensors: SensorModel) -> list[str]:
    ids = [samples] if isinstance(samples, str) else list(samples)
    if not ids:
        raise ConfigError("no samples given.")
    if cfg.protocol in ("measurement", "estimate") and len(sensors.measured) < len(STATES):
        raise ConfigError(
            f"the {cfg.protocol} protocol identifies a {len(STATES)}-state model "
            "from measurements, which needs every state measured; use "
            "protocol=offline (or the optimistic protocol=truth) with a partial sensor layout."
        )
    return [get_sample(s).sample for s in ids]


def _physics_where_it_applies(cfg: EstimationConfig, ids: list[str], say) -> EstimationConfig:
    """The physics baseline off for samples of your own runs (with a note).

    It is the built-in model of the paper's turbine driven by the paper's load cases, so it
    means nothing for another turbine's or another sea state's files.
    """
    from workbench.data.cases import RunCase, get_case

    if not (cfg.baseline.physics or cfg.baseline.oracle):
        return cfg
    own = [s for s in ids if isinstance(get_case(get_sample(s).dlc), RunCase)]
    if not own:
        return cfg
    say(
        "physics baseline off: it models the paper's turbine under the paper's load cases, "
        f"and {len(own)} sample(s) come from your own runs"
    )
    off = dataclasses.replace(cfg.baseline, physics=False, oracle=False)
    return dataclasses.replace(cfg, baseline=off)


def prepare_batch(ids, cfg, source, sensors, say, physics=None) -> tuple[Batch, list]:
    """Prepare every sample and its physics baseline (which needs the whole record).

    Parameters
    ----------
    ids : list of str
        Sample ids.
    cfg : EstimationConfig
        Settings.
    source : BuiltinSource or OpenFASTSource or None
        Data source.
    sensors : SensorModel
        Sensor model.
    say : callable
        ``say(message)`` for progress.
    physics : PhysicsColumns, optional
        The physics baselines (default: a fresh one).

    Returns
    -------
    (Batch, list of dict)
        The runs of every variant on every sample, and the physics columns per sample
        (name -> (T_seg, 16) scaled estimates).
    """
    physics = physics if physics is not None else PhysicsColumns()
    from workbench.data import load_sample

    preps, phys, train = [], [], []
    for i, s in enumerate(ids):
        say(f"preparing {s} ({i + 1}/{len(ids)})")
        full = load_sample(s, source=source, sensors=sensors, span="record")
        p = prepare(
            s,
            sensors=sensors,
            history_s=cfg.history_s,
            segment_s=cfg.segment_s,
            input_lags=cfg.model.input_lags,
            record=full,
        )
        preps.append(p)
        if cfg.protocol == "offline":
            train.append(_training_stretch(full, p, cfg))
        cols = physics.columns(s, source, sensors, p, cfg, full)
        if cfg.baseline.naive:
            cols.update(naive_columns(p, sensors, cfg))
        phys.append(cols)
        del full  # only the stretch in use stays alive
    t_len = preps[0].xs.shape[0]
    if any(p.xs.shape[0] != t_len for p in preps):
        raise DataError("samples have records of different lengths; use one source and history.")
    n_f, d = len(cfg.filters), cfg.model.delays
    measured = np.array([s in sensors.measured for s in STATES])
    h = np.eye(len(STATES))[measured]
    ident = [_identification_data(p, cfg.protocol) for p in preps]
    inputs = np.stack([p.us for p in preps])
    batch = Batch(
        preps=preps,
        sample=np.repeat(np.arange(len(ids)), n_f),
        variant=np.tile(np.arange(n_f), len(ids)),
        measured=measured,
        h=np.hstack([h, np.zeros((h.shape[0], len(STATES) * (d - 1)))]),
        start=cfg.model.window + d - 1,  # first prior: a full window of embedded rows
        seg_start=int(np.argmax(preps[0].seg)),
        id_data=np.stack([embed(z, d) for z in ident]),
        inputs=inputs if cfg.model.control else np.zeros_like(inputs),
        train=[(embed(x, d), u if cfg.model.control else 0 * u) for x, u in train] or None,
    )
    return batch, phys


def _identification_data(p: Prepared, protocol: str) -> np.ndarray:
    """What the windows are identified from (module docstring of :mod:`.config`)."""
    if protocol == "truth":
        return p.xs
    if protocol == "offline":  # shape only: the model comes from the training stretch
        return np.where(np.isfinite(p.ys), p.ys, 0.0)
    return fill_gaps(p.ys)


def _training_stretch(full: xr.Dataset, p: Prepared, cfg: EstimationConfig) -> tuple:
    """Scaled clean states and inputs of the ``offline_train_s`` before the stretch."""
    t_len = int(round(cfg.offline_train_s / DT))
    i_s = int(np.searchsorted(full["time"].values, p.ds["time"].values[0] - 0.5 * DT))
    if i_s < t_len:
        raise DataError(
            f"the offline protocol needs {cfg.offline_train_s:g} s of record before the "
            f"stretch of {p.sample}; the record has {i_s * DT:g} s (lower offline_train_s)."
        )
    part = full.isel(time=slice(i_s - t_len, i_s))
    x = p.scaler.transform(state_matrix(part, "truth"))
    u = input_matrix(part)
    us = scale_inputs(u, p.input_mean, p.input_std)  # the stretch's own input scaling
    return x, lagged(us, cfg.model.input_lags)


def _model_source(batch: Batch, cfg: EstimationConfig) -> ModelSource:
    """W-DMD models of every run: over the whole record, or online from the posteriors."""
    rows = batch.sample
    r_diag = np.stack([_full_noise(p.r_diag, batch) for p in batch.preps])
    scale = np.stack([p.std for p in batch.preps])
    if cfg.protocol == "offline":
        return _offline_model(batch, cfg)
    if cfg.protocol != "estimate":
        return WindowedSource(
            batch.id_data,
            batch.inputs,
            cfg.model,
            cfg.refresh,
            rows=rows,
            start=batch.start,
            dt=DT,
            coordinates=cfg.coordinates,
            h=batch.h,
            r_diag=r_diag,
            scale=scale,
        )
    big_l, k = cfg.model.window, batch.start
    return OnlineWindowedSource(
        cfg.model,
        batch.id_data[rows, k - big_l : k],
        batch.inputs[rows, k - big_l : k - 1],
        start=k,
        dt=DT,
        coordinates=cfg.coordinates,
        h=batch.h,
        inputs=batch.inputs[rows],
        r_diag=r_diag[rows],
        scale=scale[rows],
    )


def _offline_model(batch: Batch, cfg: EstimationConfig) -> FixedModel:
    """One (A, B) per sample from its whole training stretch, for every run of the sample."""
    models = [
        _offline_fit(x, u, cfg, p.std) for (x, u), p in zip(batch.train, batch.preps, strict=True)
    ]
    a = np.stack([m.A for m in models])[batch.sample]
    return FixedModel(a, np.stack([m.B for m in models])[batch.sample])


def _offline_fit(x: np.ndarray, u: np.ndarray, cfg: EstimationConfig, std: np.ndarray) -> DMDcModel:
    """The configured identification over one long window (T_train snapshots).

    The training data are clean (the truth), so the noise-robust methods see zero sensor
    noise; ``std`` (16,) are the channel scales of the kinematic structure.
    """
    window = dataclasses.replace(cfg.model, window=x.shape[0])
    n_x = x.shape[1]
    scale = np.tile(std, n_x // len(STATES))
    return fit_window(x.T, u[:-1].T, window, DT, r_diag=np.zeros(n_x), scale=scale)


def _full_noise(r_diag: np.ndarray, batch: Batch) -> np.ndarray:
    """(16 d,) sensor noise variance per model channel (0 where unmeasured)."""
    return np.tile(full_noise(r_diag, batch.measured), batch.id_data.shape[2] // len(STATES))


def _initial(batch: Batch, cfg: EstimationConfig, src) -> tuple:
    """x0, P0, Q0, R0 per run (module docstring) and the filter's observation matrix."""
    n_x, k, big_l = batch.id_data.shape[2], batch.start, cfg.model.window
    bsz = batch.sample.size
    x0, p0, q0 = np.zeros((bsz, n_x)), np.zeros((bsz, n_x, n_x)), np.zeros((bsz, n_x, n_x))
    r0 = np.zeros((bsz, batch.h.shape[0], batch.h.shape[0]))
    first = {}
    for s, p in enumerate(batch.preps):
        x, u = batch.id_data[s, k - big_l : k].T, batch.inputs[s, k - big_l : k - 1].T
        rn = _full_noise(p.r_diag, batch)
        if cfg.protocol == "offline":  # the fixed model and its residual on the training data
            x, u = batch.train[s][0].T, batch.train[s][1][:-1].T
            first[s] = _offline_fit(batch.train[s][0], batch.train[s][1], cfg, p.std)
        else:
            sc = np.tile(p.std, n_x // 16)
            first[s] = fit_window(x, u, cfg.model, DT, r_diag=rn, scale=sc)
        noisy = cfg.q0_noise_correction and cfg.protocol == "measurement"
        q_s = residual_q0(x, u, first[s].A, first[s].B, rn if noisy else None)
        pd = np.ones(len(STATES))
        pd[batch.measured] = p.r_diag
        rows = batch.sample == s
        x0[rows] = np.nan_to_num(embed(p.ys, n_x // 16)[k - 1])
        p0[rows] = np.diag(np.tile(pd, n_x // 16))
        q0[rows] = q_s
        r0[rows] = cfg.r0_scale * np.diag(p.r_diag)
    q0 = cfg.q0_scale * project_psd(q0, 1e-6)[0]
    if cfg.coordinates != "reduced":
        return x0, p0, q0, r0, batch.h
    uh = np.stack([first[s].U_hat for s in batch.sample])  # z = U^T x, first basis
    uht = uh.transpose(0, 2, 1)
    x0 = (uht @ x0[:, :, None])[..., 0]
    return x0, uht @ p0 @ uh, uht @ q0 @ uh, r0, batch.h @ uh[0]


def forecast_starts(batch: Batch, cfg: EstimationConfig) -> np.ndarray:
    """Forecast start steps in the segment (every ``forecast_stride_s``).

    Parameters
    ----------
    batch : Batch
        Samples.
    cfg : EstimationConfig
        Horizons and stride.

    Returns
    -------
    numpy.ndarray
    """
    horizons = np.array([int(round(hs / DT)) for hs in cfg.horizons_s])
    stride = max(1, int(round(cfg.forecast_stride_s / DT)))
    t_len = batch.id_data.shape[1]
    return np.arange(batch.seg_start, t_len - horizons.max() - 1, stride)


def _outcome(batch: Batch, cfg: EstimationConfig, res, phys, prim, starts) -> Outcome:
    """Estimates of every estimator over the segment, scored."""
    names = [f.name for f in cfg.filters]
    physics = [c for c in BASELINES if phys and all(c in p for p in phys)]
    methods = (
        ["measure", "dmd_prior", *names, *[f"{v}_prior" for v in names]]
        + (["rts"] if cfg.smoother else [])
        + physics
    )
    n, seg = len(STATES), batch.preps[0].seg
    truth = np.stack([p.xs[seg] for p in batch.preps])
    est = np.full((len(batch.preps), len(methods), int(seg.sum()), n), np.nan)
    est[:, 0] = np.stack([p.ys[seg] for p in batch.preps])
    s_of, v_of = batch.sample, batch.variant
    est[s_of, 2 + v_of] = res.x_post[..., :n]
    est[s_of, 2 + len(names) + v_of] = res.x_prior[..., :n]
    est[s_of[prim], 1] = res.x_prior[prim][..., :n]
    if cfg.smoother:
        est[s_of[res.cov_runs], methods.index("rts")] = _smoothed(res)[..., :n]
    for c in physics:
        est[:, methods.index(c)] = np.stack([p[c] for p in phys])
    sd = _uncertainty(batch, res, phys, methods, est.shape, names)
    ids = [p.sample for p in batch.preps]
    sc = score(est, truth, np.stack([p.std for p in batch.preps]), batch.measured, methods, ids)
    fskill = forecast_errors(batch, cfg, res, starts)
    diags = diagnostics(res, batch, len(methods), offset=2)
    cov = coverage(est, sd, truth, batch.measured)
    out = Outcome(batch, methods, truth, est, sc, fskill, diags, frequencies(batch, cfg), res)
    out.sd, out.coverage = sd, cov
    return out


def _uncertainty(batch: Batch, res, phys, methods, shape, names) -> np.ndarray:
    """(S, M, T, 16) posterior standard deviations, scaled, float32 (NaN: none).

    The measurement's is the known sensor noise; the filter variants' the square root of
    diag(P_k); the naive Kalman filters' their own; priors, the smoother, the low-pass and
    the physics baselines have none here.
    """
    n = len(STATES)
    sd = np.full(shape, np.nan, np.float32)  # a standard deviation needs no 16 digits
    for i, p in enumerate(batch.preps):
        sd[i, 0] = np.sqrt(full_noise(p.r_diag, batch.measured, fill=np.nan))
    sd[batch.sample, 2 + batch.variant] = np.sqrt(res.p_diag[..., :n])
    for c in methods:
        if phys and all(f"{c}:var" in p for p in phys):
            sd[:, methods.index(c)] = np.sqrt(np.stack([p[f"{c}:var"] for p in phys]))
    return sd


def naive_columns(prep, sensors, cfg: EstimationConfig) -> dict[str, np.ndarray]:
    """The naive baselines of one prepared sample over its segment.

    They run from the first step of the stretch (the history is their warm-up), on the
    measurements only (:mod:`workbench.baselines.naive`).

    Parameters
    ----------
    prep : Prepared
        The sample.
    sensors : SensorModel
        Which states are measured.
    cfg : EstimationConfig
        The frozen parameters (``baseline.kinematic_q``, ...).

    Returns
    -------
    dict of numpy.ndarray
        Name -> (T_seg, 16) scaled estimates; the two Kalman filters' posterior variances
        as ``"<name>:var"``.
    """
    r = full_noise(prep.r_diag, np.array([s in sensors.measured for s in STATES]), fill=1.0)
    est, var = naive_estimates(prep.ys, r, prep.mean, prep.std, DT, cfg.baseline.naive_settings)
    out = {k: v[prep.seg] for k, v in est.items()}
    out.update({f"{k}:var": v[prep.seg] for k, v in var.items()})
    return out


def _smoothed(res) -> np.ndarray:
    """RTS of the stored (primary) runs over the recorded steps, in the full state."""
    reduced = res.z_post is not None
    xp, xq = (res.z_post, res.z_prior) if reduced else (res.x_post[res.cov_runs], None)
    xq = xq if reduced else res.x_prior[res.cov_runs]
    xs, _ = rts_smooth(xp, xq, res.P_post, res.P_prior, res.A_used, 0, covariances=False)
    if reduced:
        xs = np.einsum("btnr,btr->btn", res.U_used, xs)
    return xs
