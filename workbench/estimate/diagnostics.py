"""Diagnostics of one experiment: forecast skill, filter statistics, the frequency check."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.data import DT, STATES
from workbench.data.prepared import embed
from workbench.metrics import forecast_skill, frequency_check

#: Filter statistics per (sample, estimator), over the analysis segment.
DIAGNOSTICS = (
    "lambda_mean",
    "lambda_max",
    "nis_mean",
    "nees_mean",
    "refresh_count",
    "psd_q_count",
    "psd_r_count",
    "lambda_capped_count",
    "q_scale_mean",
    "r_scale_mean",
)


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


def forecast_errors(batch, cfg, res, starts: np.ndarray) -> np.ndarray:
    """(S, H) forecast skill of the primary filter: free runs from its posteriors (percent).

    Each forecast starts at a posterior of the segment with the full-state model in force
    at the next step (the one the filter's prior would use), driven by the known inputs.

    Parameters
    ----------
    batch : Batch
        Samples and runs.
    cfg : EstimationConfig
        Settings (horizons, diagnostics switch, delays).
    res : FilterResult
        The runs, with the primary's models kept at ``starts + 1``.
    starts : numpy.ndarray
        Forecast start steps.

    Returns
    -------
    numpy.ndarray
    """
    horizons = np.array([int(round(hs / DT)) for hs in cfg.horizons_s])
    out = np.full((len(batch.preps), horizons.size), np.nan)
    if not cfg.diagnostics or res.A_models is None:
        return out
    n, d = len(STATES), cfg.model.delays
    for j, i in enumerate(res.model_runs):
        s = int(batch.sample[i])
        mods = [_ModelAt(res.A_models[j, t], res.B_models[j, t]) for t in range(starts.size)]
        out[s] = forecast_skill(
            mods,
            res.x_post[i, starts - res.first],
            batch.inputs[s],
            embed(batch.preps[s].xs, d),
            starts,
            horizons,
            channels=n,
        )
    return out


def diagnostics(res, batch, n_methods: int, offset: int) -> dict[str, np.ndarray]:
    """Filter statistics per (sample, estimator) over the recorded (segment) steps.

    Parameters
    ----------
    res : FilterResult
        The runs.
    batch : Batch
        Samples and runs.
    n_methods : int
        Number of estimators.
    offset : int
        Estimator index of the first filter variant.

    Returns
    -------
    dict of numpy.ndarray
        (S, M) per :data:`DIAGNOSTICS` name (NaN for estimators that are not filters).
    """
    out = {d: np.full((len(batch.preps), n_methods), np.nan) for d in DIAGNOSTICS}
    s, m = batch.sample, offset + batch.variant
    with np.errstate(invalid="ignore"):
        out["lambda_mean"][s, m] = res.lam.mean(axis=1)
        out["lambda_max"][s, m] = res.lam.max(axis=1)
        out["nis_mean"][s, m] = np.nanmean(res.nis / np.maximum(res.n_obs, 1), axis=1)
        if np.isfinite(res.nees).any():  # per state (1 for a consistent filter); needs truth
            out["nees_mean"][s, m] = np.nanmean(res.nees, axis=1) / len(STATES)
    out["refresh_count"][s, m] = res.refreshed.sum(axis=1)
    out["psd_q_count"][s, m] = res.counters["psd_q"]
    out["psd_r_count"][s, m] = res.counters["psd_r"]
    out["lambda_capped_count"][s, m] = res.counters["lambda_capped"]
    if res.q_scale is not None:  # the adaptive filter's noise scales s_q, s_r (else 1)
        out["q_scale_mean"][s, m] = res.q_scale.mean(axis=1)
        out["r_scale_mean"][s, m] = res.r_scale.mean(axis=1)
    return out


def chi2_band(dof: float, level: float = 0.95) -> tuple[float, float]:
    """Two-sided band of a chi-square variable over its degrees of freedom, chi2_dof / dof.

    Wilson-Hilferty's cube-root normal approximation (within 1 % of the exact quantiles from
    10 degrees of freedom on), so that no statistics library is needed. For the mean NIS (or
    NEES) per degree of freedom over N steps of q channels, ``dof = N q`` if the steps were
    independent; correlated steps widen the true band.

    Parameters
    ----------
    dof : float
        Degrees of freedom.
    level : float
        Coverage of the band (0.95 or 0.99).

    Returns
    -------
    (float, float)
        Lower and upper bound of chi2_dof / dof.
    """
    z = {0.95: 1.959963984540054, 0.99: 2.5758293035489004}[level]
    a = 2.0 / (9.0 * dof)
    return (1.0 - a - z * np.sqrt(a)) ** 3, (1.0 - a + z * np.sqrt(a)) ** 3


def frequencies(batch, cfg) -> np.ndarray:
    """Heave frequency by DMD, FFT and Welch over the segment.

    Parameters
    ----------
    batch : Batch
        Samples.
    cfg : EstimationConfig
        Settings (``diagnostics`` off: NaN).

    Returns
    -------
    numpy.ndarray
        (S, 3) rad/s.
    """
    if not cfg.diagnostics:
        return np.full((len(batch.preps), 3), np.nan)
    heave = STATES.index("PtfmHeave")
    checks = [frequency_check(p.xs[p.seg].T, DT, heave) for p in batch.preps]
    return np.array([[c.omega_dmd, c.omega_fft, c.omega_welch] for c in checks])
