"""One estimation experiment: sample(s) -> W-DMD identification -> filters -> metrics.

:func:`estimate` is a pure function of its inputs (samples, :class:`EstimationConfig`, data
source, sensor model): it loads the samples, scales them (method.md §1), identifies the
windowed models (§5) under the chosen protocol, runs every requested filter variant (§6, §7)
in one batch over all samples, smooths the KF run (RTS), and returns one ``xarray.Dataset``
with the estimates and all metrics (§8) on labelled dimensions. No Hydra, no files.

Protocols (what the windows are identified from; recorded on the result):

* ``measurement`` (default, causal): the noisy measurements — only what a real digital twin
  has. Dropouts are linearly interpolated for identification only.
* ``estimate``: the filter's own posteriors (bootstrapped online, per run), measurements before
  the filter starts.
* ``truth``: the clean simulation states — the paper's apparent protocol; optimistic, and
  labelled so on every output.

Choices recorded with the result: the scaler is fitted on the noisy measurements of the 40 s
analysis segment (method.md §1; a normalisation convention for reporting, as the paper's, not
a causal estimate), unmeasured states are scaled by their truth (reporting only); the filters
start when the first full window exists (``window`` snapshots into the history), with
x^ = y, P0 = R0, Q0 = covariance of the first model's one-step residuals on its window,
R0 = the known sensor noise in scaled units; the threshold policy calibrates on the history
before the segment; metrics cover the analysis segment only.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field, replace

import numpy as np
import xarray as xr

from workbench import __version__
from workbench.data import (
    DT,
    STATES,
    BuiltinSource,
    OpenFASTSource,
    SensorModel,
    get_case,
    get_sample,
    input_matrix,
    load_sample,
    state_matrix,
)
from workbench.data.checks import check_frozen, flat_channels
from workbench.data.schema import DISPLACEMENTS, INPUTS, units
from workbench.errors import ConfigError, DataError
from workbench.filters import PRESETS, FilterSettings, rts_smooth, run_filters
from workbench.filters.astkf import project_psd
from workbench.metrics import error_share, forecast_skill, frequency_check, overall_rmse, rmse
from workbench.models.windowed import WindowConfig, WindowedDMDc, identify_stack

PROTOCOLS = ("measurement", "estimate", "truth")
OPTIMISTIC = "optimistic: identified on clean simulation states (the paper's apparent protocol)"
N_DISP = len(DISPLACEMENTS)


@dataclass(frozen=True)
class EstimationConfig:
    """Complete settings of one experiment (all recorded on the result).

    Parameters
    ----------
    window : WindowConfig
        W-DMD settings (length, rank, method, refresh policy, ...); its ``source`` is set from
        ``protocol``.
    filters : tuple of FilterSettings
        Filter variants run side by side (default: the four ablations with paper constants).
    primary : str
        Name of the variant reported as "Kalman" (and whose prior is the "DMD prior").
    protocol : {"measurement", "estimate", "truth"}
        Identification source (module docstring).
    smoother : bool
        Add the RTS smoother of the ``kf`` variant (needs ``kf`` among the filters).
    history_s : float
        Seconds of record before the analysis segment (windows, warm-up, calibration).
    segment_s : float
        Length of the analysis segment from its start, s: the paper's 40 s, or shorter for quick
        looks and smoke tests (metrics then cover only that part; recorded on the result).
    horizons_s : tuple of float
        Forecast-skill horizons, s.
    forecast_stride_s : float
        Spacing of forecast start points in the segment, s.
    keep_series : bool or tuple of str
        Keep the truth and estimate time series in the result: True (all samples), False
        (metrics only) or the sample ids whose series are kept (the others' are NaN, which
        costs nothing in a compressed file; a matrix job keeps a few showcase samples).
    q0_noise_correction : bool
        When the windows are built from measurements, subtract the sensor-noise part
        R + A R A^T from the residual covariance that initialises Q (the residual of a noisy
        window is e = w + v_(k+1) - A v_k); eigenvalues floored at 1e-4 of the mean sensor
        noise variance.
    physics : bool
        Add ``physics_kf``: a steady-state KF on the built-in simulator's own linearisation at
        the sample's operating point (:mod:`workbench.data.simulate.linear`; built-in source
        only), warmed up over ``physics_warmup_s`` before the segment.
    physics_input_uncertainty : float
        Process noise of the physics KF: this fraction of each input's standard deviation,
        propagated through B (wave excitation forces and rotor-effective wind).
    physics_warmup_s : float
        Seconds the physics KF runs before the analysis segment.
    physics_bias_std : float
        Per-step random-walk standard deviation (normalized units) of output-bias states that
        absorb slow offsets between the linearisation and the record (0: none).
    q0_scale, r0_scale : float
        Multipliers of the initial process-noise covariance Q0 (the first model's residual
        covariance) and of the filter's R (the known sensor noise); 1 = the defaults. Tuning
        knobs (``python -m workbench.tune``): R != 1 deliberately mis-states the noise.
    diagnostics : bool
        Compute the heave frequency check and the forecast skill (False in tuning trials,
        where only the RMSE counts; the variables are then NaN).
    coordinates : {"full", "reduced"}
        Filter in full coordinates (A = U^ A~ U^T, 16 x 16; default) or in the reduced
        coordinates z = U^T x with H_z = H U^, carried over at each refresh with
        T = U^_k^T U^_(k-1) (method.md §4); estimates are mapped back, x = U^ z.
    """

    window: WindowConfig = field(default_factory=WindowConfig)
    filters: tuple[FilterSettings, ...] = tuple(
        PRESETS[k] for k in ("kf", "stf", "sage_husa", "astkf")
    )
    primary: str = "astkf"
    protocol: str = "measurement"
    smoother: bool = True
    history_s: float = 20.0
    segment_s: float = 40.0
    horizons_s: tuple[float, ...] = (1.0, 2.0, 3.0, 4.0, 5.0)
    forecast_stride_s: float = 1.0
    keep_series: bool | tuple[str, ...] = True
    q0_noise_correction: bool = True
    physics: bool = True
    physics_input_uncertainty: float = 0.1
    physics_warmup_s: float = 300.0
    physics_bias_std: float = 0.005
    coordinates: str = "full"
    q0_scale: float = 1.0
    r0_scale: float = 1.0
    diagnostics: bool = True

    def __post_init__(self) -> None:
        if self.window.delays > 1 and not self.window.fast:
            raise ConfigError(
                "a delay embedding (delays > 1) needs the ls or proctor W-DMD, got "
                f"method={self.window.method!r} with kinematic={self.window.kinematic}."
            )
        for name in ("q0_scale", "r0_scale"):
            v = getattr(self, name)
            if not (isinstance(v, int | float) and not isinstance(v, bool) and v > 0):
                raise ConfigError(f"{name} must be a positive number, got {v!r}.")
        if self.coordinates not in ("full", "reduced"):
            raise ConfigError(f"coordinates must be 'full' or 'reduced', got {self.coordinates!r}.")
        if self.protocol not in PROTOCOLS:
            raise ConfigError(
                f"unknown protocol {self.protocol!r}; expected one of {', '.join(PROTOCOLS)}."
            )
        names = [f.name for f in self.filters]
        if len(set(names)) != len(names):
            raise ConfigError(f"filter variant names must be unique, got {names}.")
        if self.primary not in names:
            raise ConfigError(
                f"the primary filter {self.primary!r} is not among the variants {names}."
            )
        if self.smoother and "kf" not in names:
            raise ConfigError("the RTS smoother needs the 'kf' variant among the filters.")
        if self.window.source != self.protocol:
            object.__setattr__(self, "window", replace(self.window, source=self.protocol))
        need = (
            self.window.length * DT
            + max(f.calibration_s for f in self.filters)
            + max(f.horizon_s for f in self.filters)
            + 1.0
        )
        if self.window.refresh == "threshold" and self.history_s < need:
            raise ConfigError(
                f"the threshold policy needs history_s >= {need:.1f} s (window, "
                f"calibration and horizon before the segment), got "
                f"{self.history_s} s."
            )
        if not (max(self.horizons_s) < self.segment_s <= 40.0):
            raise ConfigError(
                f"segment_s must be longer than the longest forecast horizon "
                f"({max(self.horizons_s):g} s) and at most the paper's 40 s, got {self.segment_s}."
            )
        if self.history_s < self.window.length * DT:
            raise ConfigError(
                f"history_s ({self.history_s} s) must cover one window "
                f"({self.window.length * DT:.2f} s)."
            )

    def to_dict(self) -> dict:
        """Plain nested dict (provenance)."""
        return asdict(self)


@dataclass
class _Prepared:
    sample: str
    ds: xr.Dataset
    seg: np.ndarray  # bool (T,)
    mean: np.ndarray
    std: np.ndarray
    xs: np.ndarray  # (T, n) scaled truth
    ys: np.ndarray  # (T, n) scaled measurements (NaN if missing / unmeasured)
    us: np.ndarray  # (T, m) scaled inputs
    r_diag: np.ndarray  # (q,) known noise variance, scaled
    phys: np.ndarray | None = None  # (Tseg, n) physics-KF estimates, scaled


def _prepare(
    sample: str,
    source,
    sensors: SensorModel,
    history_s: float,
    input_lags: tuple[int, ...] = (0,),
    *,
    segment_s: float = 40.0,
    cfg: EstimationConfig | None = None,
) -> _Prepared:
    full = load_sample(sample, source=source, sensors=sensors, span="record")
    seg_full = full["in_segment"].values.astype(bool)
    i0 = int(np.argmax(seg_full))
    n_seg = int(round(segment_s / DT))
    if n_seg < int(seg_full.sum()):  # a shortened analysis segment (quick looks, smoke tests)
        seg_full = seg_full.copy()
        seg_full[i0 + n_seg :] = False
        full["in_segment"].values[:] = seg_full
        full.attrs["segment_end_s"] = float(full["time"].values[i0 + n_seg - 1] + DT)
    i1 = i0 + int(seg_full.sum())
    ds = full.isel(time=slice(max(0, i0 - int(round(history_s / DT))), i1))
    check_frozen(ds)  # stuck sensors over exactly the stretch used (segment + history)
    seg = ds["in_segment"].values.astype(bool)
    x = state_matrix(ds, "truth")
    y = state_matrix(ds, "measurement")
    u = input_matrix(ds)
    measured = np.array([s in sensors.measured for s in STATES])
    mean, std = x[seg].mean(axis=0), x[seg].std(axis=0)  # unmeasured states: truth (reporting)
    mean[measured] = np.nanmean(y[seg][:, measured], axis=0)
    std[measured] = np.nanstd(y[seg][:, measured], axis=0)
    if np.any(flat_channels(mean, std)):
        j = int(np.argmax(flat_channels(mean, std)))
        raise DataError(
            f"cannot scale {STATES[j]!r} in {sample}: it is constant over the analysis segment."
        )
    um, us_ = u[seg].mean(axis=0), u[seg].std(axis=0)
    us_ = np.where(us_ > 1e-12 * np.maximum(1.0, np.abs(um)), us_, 1.0)  # constant input
    u = (u - um) / us_
    if len(input_lags) > 1:  # delayed copies of the inputs as extra regressors (FIR input)
        u = np.hstack(
            [np.vstack([np.repeat(u[:1], d, axis=0), u[: u.shape[0] - d]]) for d in input_lags]
        )
        um, us_ = np.zeros(u.shape[1]), np.ones(u.shape[1])
    noise = np.array([ds[f"{s}_meas"].attrs["noise_std"] for s in sensors.measured])
    r_diag = (noise / std[measured]) ** 2
    prep = _Prepared(sample, ds, seg, mean, std, (x - mean) / std, (y - mean) / std, u, r_diag)
    if cfg is not None and cfg.physics:
        prep.phys = _physics_memo(sample, source, sensors, prep, cfg, full)
    return prep


_PHYSICS_MEMO: dict[tuple, np.ndarray | None] = {}


def _physics_memo(sample, source, sensors, prep, cfg, full) -> np.ndarray | None:
    """The physics-KF estimates, memoised in the process (sweeps repeat them per setting).

    The key holds everything the estimates depend on: sample, source, sensor model, segment
    length and the physics settings; the function is deterministic, so a hit is exact.
    """
    src = source if source is not None else BuiltinSource()
    key = (
        sample,
        repr(src),
        repr(sensors),
        int(prep.seg.sum()),
        cfg.physics_input_uncertainty,
        cfg.physics_warmup_s,
        cfg.physics_bias_std,
    )
    if key not in _PHYSICS_MEMO:
        if len(_PHYSICS_MEMO) >= 128:
            _PHYSICS_MEMO.pop(next(iter(_PHYSICS_MEMO)))
        _PHYSICS_MEMO[key] = _physics_estimates(sample, src, sensors, prep, cfg, full)
    return _PHYSICS_MEMO[key]


def _embed(z: np.ndarray, d: int) -> np.ndarray:
    """Delay embedding of a (T, n) series: rows [z_k, z_(k-1), ..., z_(k-d+1)] (first row padded).

    The padded rows (k < d - 1) are never used: windows and filters start at L + d - 1.
    """
    if d == 1:
        return z
    blocks = [z]
    for j in range(1, d):
        blocks.append(np.vstack([np.repeat(z[:1], j, axis=0), z[:-j]]))
    return np.hstack(blocks)


def _fill_gaps(y: np.ndarray) -> np.ndarray:
    """Linear interpolation of NaN runs per channel (identification data only)."""
    out = y.copy()
    t = np.arange(y.shape[0])
    for j in range(y.shape[1]):
        bad = ~np.isfinite(out[:, j])
        if bad.all():
            raise DataError(f"channel {STATES[j]!r} has no measurements to identify from.")
        if bad.any():
            out[bad, j] = np.interp(t[bad], t[~bad], out[~bad, j])
    return out


class _Provider:
    """Model callback for the filter engine: W-DMD models per run under the refresh policy."""

    def __init__(
        self,
        preps: list[_Prepared],
        run_sample: np.ndarray,
        cfg: EstimationConfig,
        start: int,
        h: np.ndarray,
    ) -> None:
        self.cfg = cfg
        self.wc = cfg.window
        self.run_sample = run_sample
        self.start = start
        self.h = h
        self.reduced = cfg.coordinates == "reduced"
        big_l = self.wc.length
        t_len = preps[0].xs.shape[0]
        self.u = np.stack([p.us for p in preps])  # (S, T, m)
        if not self.wc.control:  # plain DMD: no input regressors, B = 0
            self.u = np.zeros_like(self.u)
        self.online = cfg.protocol == "estimate"
        ids = [p.xs if cfg.protocol == "truth" else _fill_gaps(p.ys) for p in preps]
        ids = [_embed(z, self.wc.delays) for z in ids]  # Hankel W-DMD: embedded channels
        self.id_data = np.stack(ids)  # (S, T, n) identification data (estimate: history only)
        n, m, r = self.id_data.shape[2], self.u.shape[2], self.wc.rank
        bsz = run_sample.size
        self.current = np.full(bsz, big_l - 1)
        self.end_at = np.full((bsz, t_len), big_l - 1)  # window end in force at each step
        self.r_diag = np.stack([p.r_diag for p in preps])
        self.moved = np.zeros(len(preps), int)  # eigenvalues moved by the stabilisation
        self.scale = np.stack([p.std for p in preps])
        self.lazy = not self.wc.fast
        if self.lazy and self.reduced:
            raise ConfigError(
                "reduced coordinates need the ls or proctor W-DMD (a basis U^); "
                f"{self.wc.method!r} gives full-state models."
            )
        if self.online:
            self.hist = self.id_data[run_sample].copy()  # per run, overwritten by posteriors
            self.m = {
                "A": np.zeros((bsz, n, n)),
                "B": np.zeros((bsz, n, m)),
                "A_tilde": np.zeros((bsz, r, r)),
                "B_tilde": np.zeros((bsz, r, m)),
                "U_hat": np.zeros((bsz, n, r)),
            }
            self._identify_runs(np.arange(bsz), start)
            self.uh_at = np.zeros((bsz, t_len, n, r)) if self.reduced else None
        elif self.lazy:
            self.cache: dict[tuple[int, int], tuple[np.ndarray, np.ndarray]] = {}
            self.a_all = self.b_all = None
        else:
            ends = np.arange(big_l - 1, t_len - 1)
            if self.wc.refresh == "every_n":  # only the windows the policy will use
                ends = np.arange(start - 1, t_len - 1, self.wc.every_n)
            elif self.wc.refresh == "never":
                ends = np.array([start - 1])
            keys = ("A", "B") + (("A_tilde", "B_tilde", "U_hat") if self.reduced else ())
            shapes = {
                "A": (n, n),
                "B": (n, m),
                "A_tilde": (r, r),
                "B_tilde": (r, m),
                "U_hat": (n, r),
            }
            self.all = {k_: np.zeros((len(preps), t_len) + shapes[k_]) for k_ in keys}
            for s, data in enumerate(self.id_data):
                ms = WindowedDMDc(data.T, self.u[s].T, self.wc, DT).identify(ends)
                for k_ in keys:
                    self.all[k_][s, ends] = getattr(ms, k_)
            self.a_all, self.b_all = self.all["A"], self.all["B"]
        self.prev_uh = self.basis()

    def robust_model(
        self, s: int, end: int, data: np.ndarray | None = None
    ) -> tuple[np.ndarray, np.ndarray]:
        """A noise-robust model of sample ``s`` on the window ending at ``end`` (cached)."""
        from workbench.models.robust import fit_robust

        key = (s, end)
        if data is None and key in self.cache:
            return self.cache[key]
        big_l = self.wc.length
        x = (self.id_data[s] if data is None else data)[end - big_l + 1 : end + 1].T
        u = self.u[s, end - big_l + 1 : end].T
        a, b, info = fit_robust(
            x,
            u,
            method=self.wc.method,
            dt=DT,
            r_diag=self.r_diag[s],
            rank=self.wc.rank if self.wc.rank < x.shape[0] else None,
            iv_lags=self.wc.iv_lags,
            tlsq_rank=self.wc.tlsq_rank,
            kinematic=self.wc.kinematic,
            scale=self.scale[s],
            stabilize_rho=self.wc.stabilize,
        )
        self.moved[s] += info["moved_eigs"]
        if data is None:
            self.cache[key] = (a, b)
        return a, b

    def full_model(self, s: int, end: int) -> tuple[np.ndarray, np.ndarray]:
        """The full-state (A, B) of sample ``s`` identified on the window ending at ``end``."""
        if self.lazy:
            return self.robust_model(s, end)
        return self.a_all[s, end], self.b_all[s, end]

    def basis(self) -> np.ndarray | None:
        """U^ of the model each run has in force (reduced coordinates), else None."""
        if not self.reduced:
            return None
        if self.online:
            return self.m["U_hat"].copy()
        return self.all["U_hat"][self.run_sample, self.current]

    def _identify_runs(self, runs: np.ndarray, k: int) -> None:
        big_l = self.wc.length
        if self.lazy:
            for i in runs:
                a, b = self.robust_model(int(self.run_sample[i]), k - 1, data=self.hist[i])
                self.m["A"][i], self.m["B"][i] = a, b
            return
        xw = self.hist[runs, k - big_l : k].transpose(0, 2, 1)  # (K, n, L) ending at k-1
        uw = self.u[self.run_sample[runs], k - big_l : k - 1].transpose(0, 2, 1)
        res = identify_stack(xw, uw, self.wc)
        for key in self.m:
            self.m[key][runs] = res[key]

    def full_state(self, z: np.ndarray, runs: np.ndarray | None = None) -> np.ndarray:
        """Map reduced-coordinate series (B, T, r) to full ones, x = U^ z, basis in force."""
        runs = np.arange(self.run_sample.size) if runs is None else np.asarray(runs)
        if self.online:
            uh = self.uh_at[runs]
        else:
            uh = self.all["U_hat"][self.run_sample[runs][:, None], self.end_at[runs]]
        return np.einsum("btnr,btr->btn", uh, z)

    def __call__(self, k: int, want: np.ndarray, post: np.ndarray) -> tuple:
        policy = self.wc.refresh
        if policy == "every":
            refresh = np.ones(want.size, bool)
        elif policy == "every_n":
            refresh = np.full(want.size, (k - self.start) % self.wc.every_n == 0)
        elif policy == "never":
            refresh = np.zeros(want.size, bool)
        else:
            refresh = want.copy()
        if k == self.start:
            refresh[:] = True
        self.refreshed_now = refresh.copy()  # read by the filter engine (refresh counts)
        if self.online:
            if k - 1 >= self.start:
                prev = post[:, k - 1]
                if self.reduced:  # the posterior is in the basis of step k-1
                    prev = np.einsum("bnr,br->bn", self.uh_at[:, k - 1], prev)
                self.hist[:, k - 1] = prev
            runs = np.nonzero(refresh)[0]
            if runs.size and k > self.start:
                self._identify_runs(runs, k)
            mods = self.m
        elif self.lazy:
            self.current = np.where(refresh, k - 1, self.current)
            if not hasattr(self, "_cur_a"):
                n_, m_ = self.id_data.shape[2], self.u.shape[2]
                self._cur_a = np.zeros((want.size, n_, n_))
                self._cur_b = np.zeros((want.size, n_, m_))
            for i in np.nonzero(refresh)[0]:
                self._cur_a[i], self._cur_b[i] = self.robust_model(
                    int(self.run_sample[i]), int(self.current[i])
                )
            mods = {"A": self._cur_a, "B": self._cur_b}
        else:
            self.current = np.where(refresh, k - 1, self.current)
            s = self.run_sample
            mods = {key: val[s, self.current] for key, val in self.all.items()}
        self.end_at[:, k] = self.current
        if not self.reduced:
            return mods["A"], mods["B"]
        uh = mods["U_hat"]
        if self.online:
            self.uh_at[:, k] = uh
        t_k = None
        if k > self.start and refresh.any():
            t_k = uh.transpose(0, 2, 1) @ self.prev_uh  # z_new = U^_k^T U^_(k-1) z_old
        self.prev_uh = uh.copy()
        return mods["A_tilde"], mods["B_tilde"], self.h @ uh, t_k


def _physics_estimates(
    sample: str,
    source,
    sensors: SensorModel,
    prep: _Prepared,
    cfg: EstimationConfig,
    full: xr.Dataset | None = None,
) -> np.ndarray | None:
    """Scaled estimates of the 16 states by the physics KF over the sample's segment, or None."""
    from workbench.data.simulate import SimulatorParams
    from workbench.data.simulate.linear import linearize, physics_inputs
    from workbench.data.sources import _model
    from workbench.filters.steady import run_steady_state, steady_state_gain

    src = source if source is not None else BuiltinSource()
    if not isinstance(src, BuiltinSource):
        return None
    params = src.params if src.params is not None else SimulatorParams()
    model = _model(params)
    if full is None:
        full = load_sample(sample, source=src, sensors=sensors, span="record")
    seg = full["in_segment"].values.astype(bool)
    k0 = int(np.argmax(seg))
    k1 = int(np.nonzero(seg)[0][-1]) + 1
    kstart = max(0, k0 - int(round(cfg.physics_warmup_s / DT)))
    force, rotor = physics_inputs(model, full["Wave1Elev"].values, full["Wind1VelX"].values)
    # quasi-static operating point: a trailing 30 s mean of the rotor-effective wind; the
    # outputs' equilibrium follows it (static map, interpolated), the linear dynamics are those
    # at the mean operating wind of the run (quasi-LPV) - this keeps ramps and slow wind
    # changes from appearing as large constant errors of the slow channels
    nav = int(round(30.0 / DT))
    csum = np.concatenate([[0.0], np.cumsum(rotor)])
    idx = np.arange(rotor.size)
    lo = np.maximum(0, idx - nav + 1)
    u_slow = (csum[idx + 1] - csum[lo]) / (idx + 1 - lo)
    u_op = float(u_slow[kstart:k1].mean())
    measured = np.array([s in sensors.measured for s in STATES])
    y = ((state_matrix(full, "measurement") - prep.mean) / prep.std)[:, measured]
    noise = np.array([full[f"{s}_meas"].attrs["noise_std"] for s in sensors.measured])
    # platform velocity std for the equivalent drag: measured rates (noise removed); for an
    # unmeasured rate, the measured displacement std times the case's peak wave frequency
    case = get_case(get_sample(sample).dlc)
    w_peak = 2 * np.pi / case.tp if case.wave != "still" else 0.0
    vstd = []
    for s in STATES[:6]:
        for name, factor in ((f"{s}_dot", 1.0), (s, w_peak)):
            if f"{name}_meas" in full:
                v = full[f"{name}_meas"].values[kstart:k0]
                nstd = full[f"{name}_meas"].attrs["noise_std"]
                vstd.append(factor * np.sqrt(max(np.nanvar(v) - nstd**2, 0.0)))
                break
        else:
            vstd.append(0.0)
    vstd = np.array(vstd) * np.r_[1, 1, 1, np.pi / 180, np.pi / 180, np.pi / 180]
    current = src.current if src.current is not None else get_case(get_sample(sample).dlc).current
    lm = linearize(model, u_op, current=current, velocity_std=vstd)
    t_len = y.shape[0]
    w = np.zeros((t_len, 14))
    w[:, :6] = force
    w[:-1, 6:12] = force[1:]
    w[-1, 6:12] = force[-1]
    w[:, 12] = rotor - u_slow
    w[:-1, 13] = rotor[1:] - u_slow[:-1]
    w[-1, 13] = rotor[-1] - u_slow[-1]
    grid = np.linspace(u_slow[kstart:k1].min(), u_slow[kstart:k1].max(), 9)
    y_static = np.array([_static_outputs(model, float(ug), current) for ug in grid])
    y_eq = np.array([np.interp(u_slow, grid, y_static[:, j]) for j in range(len(STATES))]).T
    y_eq += lm.y_op - _static_outputs(model, u_op, current)  # the linearisation's own offsets
    c_all = lm.C / prep.std[:, None]
    d_all = lm.D / prep.std[:, None]
    off_all = np.zeros(len(STATES))
    c, d, offset = c_all[measured], d_all[measured], off_all[measured]
    r = np.diag((noise / prep.std[measured]) ** 2)
    wstd = w[kstart:k0].std(axis=0)
    q = lm.B @ np.diag((cfg.physics_input_uncertainty * wstd) ** 2) @ lm.B.T
    q += 1e-12 * np.eye(lm.order)
    a_m, b_m = lm.A, lm.B
    if cfg.physics_bias_std > 0:  # random-walk biases of the measured outputs absorb slow
        # offsets between the linearisation and the record (unmeasured ones would be unobservable)
        nb, na = int(measured.sum()), lm.A.shape[0]
        a_m = np.block([[lm.A, np.zeros((na, nb))], [np.zeros((nb, na)), np.eye(nb)]])
        b_m = np.vstack([lm.B, np.zeros((nb, lm.B.shape[1]))])
        c = np.hstack([c, np.eye(nb)])
        c_all = np.hstack([c_all, np.eye(len(STATES))[:, measured]])
        q = np.block(
            [[q, np.zeros((na, nb))], [np.zeros((nb, na)), cfg.physics_bias_std**2 * np.eye(nb)]]
        )
    gain = steady_state_gain(a_m, c, q, r)
    y = y - ((y_eq - prep.mean) / prep.std)[:, measured]  # deviation from the equilibrium
    est = run_steady_state(
        a_m, b_m, c, d, offset, gain, y, w, kstart, k1, outputs=(c_all, d_all, off_all)
    )
    est += (y_eq - prep.mean) / prep.std
    return est[seg]


def _static_outputs(model, wind: float, current: float) -> np.ndarray:
    """The 16 outputs (physical units) at the static equilibrium for a steady wind."""
    st = model.steady_state(wind, current)
    q = st["q"] * np.r_[1, 1, 1, 180 / np.pi, 180 / np.pi, 180 / np.pi, 1]
    return np.concatenate([q, [st["omega"] * 30 / np.pi], np.zeros(8)])


def _residual_cov(
    data: np.ndarray, u: np.ndarray, a: np.ndarray, b: np.ndarray, end: int, length: int
) -> np.ndarray:
    x = data[end - length + 1 : end + 1]
    uu = u[end - length + 1 : end]
    res = x[1:] - (x[:-1] @ a.T + uu @ b.T)
    return np.cov(res.T)


def estimate(
    samples: str | list[str],
    config: EstimationConfig | None = None,
    *,
    source: BuiltinSource | OpenFASTSource | None = None,
    sensors: SensorModel | None = None,
    progress=None,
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
        ``progress(message)`` called as samples are prepared (e.g. a log function).

    Returns
    -------
    xarray.Dataset
        Dimensions ``sample``, ``estimator`` (measure, dmd_prior, the filter variants, rts; not
        called ``method`` because xarray's ``sel`` reserves that keyword), ``variable`` (16
        states), ``step`` (segment steps),
        ``horizon``, ``group``; estimates (scaled units), RMSE (scaled and physical), overall
        RMSE (8 displacement channels and all 16), error shares, ratio to the measurement,
        forecast skill, filter diagnostics, frequency check; every setting in the attributes.
    """
    cfg = config or EstimationConfig()
    sensors = sensors or SensorModel()
    ids = [samples] if isinstance(samples, str) else list(samples)
    if not ids:
        raise ConfigError("no samples given.")
    ids = [get_sample(s).sample for s in ids]
    if cfg.protocol in ("measurement", "estimate") and len(sensors.measured) < len(STATES):
        raise ConfigError(
            f"the {cfg.protocol} protocol identifies a {len(STATES)}-state model "
            "from measurements, which needs every state measured; use "
            "protocol=truth with a partial sensor layout."
        )
    preps = []
    for i_s, s in enumerate(ids):
        if progress is not None:
            progress(f"preparing {s} ({i_s + 1}/{len(ids)})")
        preps.append(
            _prepare(
                s,
                source,
                sensors,
                cfg.history_s,
                cfg.window.input_lags,
                segment_s=cfg.segment_s,
                cfg=cfg,
            )
        )
    t_len = preps[0].xs.shape[0]
    if any(p.xs.shape[0] != t_len for p in preps):
        raise DataError("samples have records of different lengths; use one source and history.")
    n = len(STATES)
    measured = np.array([s in sensors.measured for s in STATES])
    h = np.eye(n)[measured]
    q = h.shape[0]
    names = [f.name for f in cfg.filters]
    n_s, n_f = len(ids), len(cfg.filters)
    run_sample = np.repeat(np.arange(n_s), n_f)
    run_filter = np.tile(np.arange(n_f), n_s)
    big_l = cfg.window.length
    n_d = cfg.window.delays
    start = big_l + n_d - 1  # first prior: a full window (of fully embedded rows) exists
    seg_start = int(np.argmax(preps[0].seg))
    if progress is not None:
        progress(
            f"identifying W-DMD models ({cfg.protocol} protocol, rank {cfg.window.rank}, "
            f"L = {big_l})"
        )
    h_state = np.hstack([h, np.zeros((q, n * (n_d - 1)))])  # measures the current block
    prov = _Provider(preps, run_sample, cfg, start, h_state)
    # initial conditions per run (n_x = 16 d states with a delay embedding)
    n_x = n * n_d
    x0 = np.zeros((run_sample.size, n_x))
    p0 = np.zeros((run_sample.size, n_x, n_x))
    q0 = np.zeros((run_sample.size, n_x, n_x))
    r0 = np.zeros((run_sample.size, q, q))
    for i, s in enumerate(run_sample):
        p = preps[s]
        x0[i] = np.nan_to_num(_embed(p.ys, n_d)[start - 1])
        pd = np.ones(n)
        pd[measured] = p.r_diag
        p0[i] = np.diag(np.tile(pd, n_d))
        r0[i] = cfg.r0_scale * np.diag(p.r_diag)
        if prov.online:
            a_first, b_first = prov.m["A"][i], prov.m["B"][i]
        else:
            a_first, b_first = prov.full_model(s, start - 1)
        q0[i] = _residual_cov(prov.id_data[s], p.us, a_first, b_first, start - 1, big_l)
        if cfg.q0_noise_correction and cfg.protocol == "measurement":
            # residuals of noisy windows: e = w + v_{k+1} - A v_k, cov = Q + R + A R A^T
            rn = np.zeros(n)
            rn[measured] = p.r_diag
            rn = np.tile(rn, n_d)
            q0[i] -= np.diag(rn) + (a_first * rn) @ a_first.T
            lam, vec = np.linalg.eigh(0.5 * (q0[i] + q0[i].T))
            q0[i] = (vec * np.maximum(lam, 1e-4 * p.r_diag.mean())) @ vec.T
    q0, _ = project_psd(q0, 1e-6)
    q0 = cfg.q0_scale * q0
    h_run = h_state
    if cfg.coordinates == "reduced":  # z = U^T x in the first model's basis
        uh0 = prov.basis()
        uht = uh0.transpose(0, 2, 1)
        x0 = (uht @ x0[:, :, None])[..., 0]
        p0, q0 = uht @ p0 @ uh0, uht @ q0 @ uh0
        h_run = h @ uh0[0]
    y = np.stack([p.ys[:, measured] for p in preps])[run_sample]
    u = np.stack([p.us for p in preps])[run_sample]
    kf_runs = run_filter == names.index("kf") if "kf" in names else np.zeros(run_sample.size, bool)
    prim = run_filter == names.index(cfg.primary)
    if progress is not None:
        progress(f"filtering {n_s} sample(s) x {n_f} variant(s)")
    res = run_filters(
        y,
        u,
        h_run,
        [cfg.filters[f] for f in run_filter],
        prov,
        x0=x0,
        p0=p0,
        q0=q0,
        r0=r0,
        start=start,
        dt=DT,
        calibration_end=seg_start,
        store_cov=kf_runs & cfg.smoother,
        threshold=np.full(run_sample.size, cfg.window.refresh == "threshold"),
        store_models=prim,
    )
    post_full, prior_full = res.x_post, res.x_prior
    if cfg.coordinates == "reduced":
        post_full, prior_full = prov.full_state(res.x_post), prov.full_state(res.x_prior)
    post_emb = post_full  # embedded posteriors (forecast starts)
    post_full, prior_full = post_full[..., :n], prior_full[..., :n]  # the current block
    # --- assemble estimates over the segment
    seg = preps[0].seg
    steps = np.nonzero(seg)[0]
    phys = [p_.phys for p_ in preps] if cfg.physics else []
    has_phys = bool(phys) and all(p_ is not None for p_ in phys)
    methods = (
        ["measure", "dmd_prior", *names]
        + (["rts"] if cfg.smoother else [])
        + (["physics_kf"] if has_phys else [])
    )
    truth = np.stack([p.xs[seg] for p in preps])  # (S, Tseg, n)
    est = np.full((n_s, len(methods), steps.size, n), np.nan)
    est[:, 0] = np.stack([p.ys[seg] for p in preps])
    for i in range(run_sample.size):
        s, f = run_sample[i], run_filter[i]
        est[s, 2 + f] = post_full[i, seg]
        if prim[i]:
            est[s, 1] = prior_full[i, seg]
    if cfg.smoother:
        rows = np.nonzero(np.isin(res.model_runs, res.cov_runs))[0]
        xs_s, _ = rts_smooth(
            res.x_post[res.cov_runs],
            res.x_prior[res.cov_runs],
            res.P_post,
            res.P_prior,
            res.A_used[rows],
            start,
        )
        if cfg.coordinates == "reduced":
            xs_s = prov.full_state(xs_s, runs=res.cov_runs)
        xs_s = xs_s[..., :n]
        for j, i in enumerate(res.cov_runs):
            est[run_sample[i], methods.index("rts")] = xs_s[j, seg]
    if has_phys:
        for s_, e_ in enumerate(phys):
            est[s_, methods.index("physics_kf")] = e_
    # --- metrics
    disp = np.arange(N_DISP)
    r_scaled = rmse(est, truth[:, None])  # (S, M, n)
    std = np.stack([p.std for p in preps])
    r_phys = r_scaled * std[:, None, :]
    overall = np.stack(
        [
            overall_rmse(est, truth[:, None], disp),
            overall_rmse(est, truth[:, None], slice(None)),
            overall_rmse(est, truth[:, None], measured_disp(sensors.measured)),
        ],
        axis=-1,
    )  # (S, M, 3): displacements, all, measured displacements (the Kalman/Measure basis)
    for g, cols in enumerate((disp, np.arange(n))):  # the raw measurement covers only what
        if not np.all(measured[cols]):  # is measured: no overall over unmeasured channels
            overall[:, 0, g] = np.nan
    # an estimate that stopped being a number (a filter that diverged to NaN) has no RMSE: a
    # mean over the steps before it would flatter it
    lost = (np.isnan(est[:, 1:]) & np.isfinite(truth[:, None])).any(axis=2)  # (S, M-1, n)
    r_scaled[:, 1:][lost] = np.nan
    r_phys[:, 1:][lost] = np.nan
    mdisp = measured_disp(sensors.measured)
    for g, cols in enumerate((disp, np.arange(n), mdisp)):
        overall[:, 1:, g][lost[..., cols].any(axis=-1)] = np.nan
    shares = np.full_like(r_scaled, np.nan)
    shares[..., :N_DISP] = error_share(est, truth[:, None], disp)
    ratio = ratio_to_measure(overall[..., 2])
    diverged = diverged_estimates(overall, truth, methods, ids)
    # forecast skill of the primary filter from its posteriors, with the model in force
    horizons = np.array([int(round(hs / DT)) for hs in cfg.horizons_s])
    stride = max(1, int(round(cfg.forecast_stride_s / DT)))
    starts = np.arange(seg_start, t_len - horizons.max() - 1, stride)
    fskill = np.full((n_s, horizons.size), np.nan)
    prim_rows = {int(r): j for j, r in enumerate(res.model_runs)}
    for i in np.nonzero(prim)[0] if cfg.diagnostics else []:
        s = run_sample[i]
        if cfg.coordinates == "full":
            j = prim_rows[int(i)]
            mods = [_ModelAt(res.A_used[j, k + 1], res.B_used[j, k + 1]) for k in starts]
        elif not prov.online:  # the full-state lift of the reduced model in force
            ends = prov.end_at[i, starts + 1]
            mods = [_ModelAt(*prov.full_model(s, int(e))) for e in ends]
        else:
            continue  # reduced coordinates with online identification: not computed (NaN)
        fskill[s] = forecast_skill(
            mods,
            post_emb[i, starts],
            prov.u[s],
            _embed(preps[s].xs, n_d),
            starts,
            horizons,
            channels=n,
        )
    # filter diagnostics per (sample, method)
    diag_names = (
        "lambda_mean",
        "lambda_max",
        "nis_mean",
        "refresh_count",
        "psd_q_count",
        "psd_r_count",
        "lambda_capped_count",
    )
    diags = {d: np.full((n_s, len(methods)), np.nan) for d in diag_names}
    for i in range(run_sample.size):
        s, m = run_sample[i], 2 + run_filter[i]
        lam = res.lam[i, seg]
        diags["lambda_mean"][s, m] = lam.mean()
        diags["lambda_max"][s, m] = lam.max()
        diags["nis_mean"][s, m] = np.nanmean(res.nis[i, seg] / res.n_obs[i, seg])
        diags["refresh_count"][s, m] = res.refreshed[i, seg].sum()
        diags["psd_q_count"][s, m] = res.counters["psd_q"][i]
        diags["psd_r_count"][s, m] = res.counters["psd_r"][i]
        diags["lambda_capped_count"][s, m] = res.counters["lambda_capped"][i]
    heave = STATES.index("PtfmHeave")
    freq = np.full((n_s, 3), np.nan)
    if cfg.diagnostics:  # one check per sample (a DMD, an FFT and a Welch estimate)
        checks = [frequency_check(p.xs[seg].T, DT, heave) for p in preps]
        freq = np.array([[c.omega_dmd, c.omega_fft, c.omega_welch] for c in checks])
    # --- dataset
    var_units = [units(v) for v in STATES]
    coords = {
        "sample": ("sample", ids),
        "estimator": (
            "estimator",
            methods,
            {
                "long_name": "estimator: the paper's columns (measure, DMD prior, Kalman "
                "variants) and the RTS smoother"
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
        "input": ("input", list(INPUTS), {"long_name": "model input"}),
        "input_units": ("input", [units(v) for v in INPUTS], {"long_name": "unit of the input"}),
        "horizon": (
            "horizon",
            np.asarray(cfg.horizons_s, float),
            {"units": "s", "long_name": "forecast horizon"},
        ),
        "dlc": ("sample", [get_sample(s).dlc for s in ids]),
        "segment": ("sample", [get_sample(s).segment for s in ids]),
    }
    scaled = {"units": "1", "scaling": "per-channel z-score of the noisy segment measurements"}
    dv = {
        "rmse": (
            ("sample", "estimator", "variable"),
            r_scaled,
            {**scaled, "long_name": "RMSE per state (normalized units)"},
        ),
        "rmse_physical": (
            ("sample", "estimator", "variable"),
            r_phys,
            {"units": "see variable_units", "long_name": "RMSE per state in physical units"},
        ),
        "rmse_overall": (
            ("sample", "estimator", "group"),
            overall,
            {**scaled, "long_name": "overall RMSE over the channels of the group"},
        ),
        "error_share": (
            ("sample", "estimator", "variable"),
            shares,
            {"units": "1", "long_name": "squared-error share over the 8 displacement channels"},
        ),
        "ratio_to_measure": (
            ("sample", "estimator"),
            ratio,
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
        "scale_mean": (
            ("sample", "variable"),
            np.stack([p.mean for p in preps]),
            {"units": "see variable_units", "long_name": "scaler mean"},
        ),
        "scale_std": (
            ("sample", "variable"),
            std,
            {"units": "see variable_units", "long_name": "scaler standard deviation"},
        ),
        "input_mean": (
            ("sample", "input"),
            np.stack([[p.ds[u].values[p.seg].mean() for u in INPUTS] for p in preps]),
            {"units": "see input_units", "long_name": "mean of the input over the segment"},
        ),
        "input_std": (
            ("sample", "input"),
            np.stack([[p.ds[u].values[p.seg].std() for u in INPUTS] for p in preps]),
            {"units": "see input_units", "long_name": "std of the input over the segment"},
        ),
        "stabilized_eigs": (
            ("sample",),
            prov.moved,
            {
                "units": "1",
                "long_name": "eigenvalues pulled inside the stability radius over all "
                "identified windows (model.stabilize)",
            },
        ),
        "freq_dmd": (
            ("sample",),
            freq[:, 0],
            {"units": "rad/s", "long_name": "dominant DMD frequency of heave (segment, full rank)"},
        ),
        "freq_fft": (("sample",), freq[:, 1], {"units": "rad/s", "long_name": "FFT peak of heave"}),
        "freq_welch": (
            ("sample",),
            freq[:, 2],
            {"units": "rad/s", "long_name": "Welch peak of heave"},
        ),
    }
    for d in diag_names:
        dv[d] = (
            ("sample", "estimator"),
            diags[d],
            {"units": "1", "long_name": d.replace("_", " ")},
        )
    if cfg.keep_series is not False:
        if cfg.keep_series is not True:  # series of the listed samples only
            hide = np.array([s_ not in set(cfg.keep_series) for s_ in ids])
            truth = truth.copy()
            truth[hide] = np.nan
            est[hide] = np.nan
        coords["step"] = ("step", np.arange(steps.size), {"long_name": "step in the segment"})
        times = np.stack([p.ds["time"].values[seg] for p in preps])
        dv["time"] = (("sample", "step"), times, {"units": "s", "long_name": "simulation time"})
        dv["truth"] = (("sample", "step", "variable"), truth, {**scaled, "long_name": "true state"})
        refr = np.zeros((n_s, len(methods), steps.size), "int8")
        for i in range(run_sample.size):
            refr[run_sample[i], 2 + run_filter[i]] = res.refreshed[i, seg]
        dv["refreshed"] = (
            ("sample", "estimator", "step"),
            refr,
            {"units": "1", "long_name": "1 where a newly identified model took over at the step"},
        )
        dv["estimate"] = (
            ("sample", "estimator", "step", "variable"),
            est,
            {**scaled, "long_name": "estimate of the state"},
        )
    out = xr.Dataset(dv, coords=coords)
    settings = cfg.to_dict()
    out.attrs.update(
        {
            "title": "W-DMD + Kalman state estimation",
            "Conventions": "CF-1.10",
            "protocol": cfg.protocol,
            "protocol_note": OPTIMISTIC
            if cfg.protocol == "truth"
            else (
                "causal: identified on the noisy measurements"
                if cfg.protocol == "measurement"
                else "causal: identified on the filter's own posteriors"
            ),
            "primary_filter": cfg.primary,
            "rank": cfg.window.rank,
            "window": cfg.window.length,
            "dmdc_method": cfg.window.method,
            "refresh": cfg.window.refresh,
            "alpha": float(dict((f.name, f.alpha) for f in cfg.filters)[cfg.primary]),
            "settings": json.dumps(settings, default=str),
            "sensor_model": preps[0].ds.attrs.get("sensor_model", ""),
            "source": preps[0].ds.attrs.get("source", ""),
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
            "diverged": json.dumps(diverged),
            "workbench_version": __version__,
            "dt": DT,
            "start_step": start,
            "segment_start_step": seg_start,
        }
    )
    return out


#: The channel groups of ``rmse_overall``.
GROUPS = ("displacements", "all", "measured")


def measured_disp(measured: tuple[str, ...]) -> np.ndarray:
    """Indices of the measured displacement channels (the basis of Kalman/Measure)."""
    return np.array([i for i in range(N_DISP) if STATES[i] in measured], dtype=int)


def ratio_to_measure(overall: np.ndarray) -> np.ndarray:
    """Each estimator's overall RMSE over that of the raw measurement (estimator 0).

    Parameters
    ----------
    overall : ndarray, shape (S, M)
        Overall RMSE over the measured displacement channels.

    Returns
    -------
    ndarray, shape (S, M)
        NaN where the measurement's RMSE is zero (noise-free sensors: nothing to improve on)
        or not finite (no displacement channel measured).
    """
    ref = overall[:, :1]
    ok = np.isfinite(ref) & (ref > 0)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(ok, overall / np.where(ok, ref, 1.0), np.nan)


def diverged_estimates(
    overall: np.ndarray, truth: np.ndarray, methods: list[str], ids: list[str]
) -> list[dict]:
    """Estimates no better than the constant segment mean (or not finite), named.

    An estimator whose overall RMSE (displacements or all states) exceeds that of the
    constant estimate "the segment mean" (zero in scaled units), or is not finite (its
    estimate diverged to NaN or infinity), does not track the states: its numbers are
    reported, but flagged so that no table presents them as an estimate.

    Parameters
    ----------
    overall : ndarray, shape (S, M, G)
        Overall RMSE per sample, estimator and group (:data:`GROUPS`).
    truth : ndarray, shape (S, T, n)
        Scaled true states of the segment.
    methods, ids : list of str
        Estimator names and sample ids.

    Returns
    -------
    list of dict
        ``sample``, ``estimator``, ``group``, ``rmse`` and ``reference`` (the mean's RMSE).
    """
    out = []
    for g, group in enumerate(GROUPS[:2]):
        cols = np.arange(N_DISP) if group == "displacements" else slice(None)
        ref = overall_rmse(np.zeros_like(truth), truth, cols)  # (S,)
        o = overall[:, 1:, g]  # the raw measurement (estimator 0) is the reference, not judged
        bad = ~np.isfinite(o) | (o > ref[:, None])
        for s_, m in zip(*np.nonzero(bad), strict=True):
            out.append(
                {
                    "sample": ids[s_],
                    "estimator": methods[m + 1],
                    "group": group,
                    "rmse": float(o[s_, m]),
                    "reference": round(float(ref[s_]), 4),
                }
            )
    return out


@dataclass(frozen=True)
class _ModelAt:
    """Minimal (A, B) holder accepted by :func:`workbench.metrics.forecast_skill`."""

    A: np.ndarray
    B: np.ndarray

    @property
    def n(self) -> int:
        """State dimension."""
        return self.A.shape[0]

    @property
    def m(self) -> int:
        """Input dimension."""
        return self.B.shape[1]
