"""The scores of one experiment (method.md §8): RMSE, overall RMSE, error shares, ratios.

All on the estimates of the analysis segment in scaled units; physical RMSE by the scaler's
standard deviations. An estimate that stopped being a number (a filter that diverged to NaN)
has no RMSE: a mean over the steps before it would flatter it.

Beside them, the spectral and fatigue scores (:func:`spectral_scores`): the error of the
estimate's power per frequency band and the ratio of its damage-equivalent load to the
truth's; unit-free, so scaled units serve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from workbench.baselines.naive import NAIVE
from workbench.data import DT, STATES
from workbench.data.schema import DISPLACEMENTS
from workbench.metrics import (
    BANDS,
    damage_equivalent_load,
    error_share,
    overall_rmse,
    psd_errors,
    rmse,
)

N_DISP = len(DISPLACEMENTS)
#: Channels of the damage-equivalent load ratio: those whose cycles are structural loads
#: (surge: the mooring lines; pitch: the tower base; TTDspFA: the tower's bending).
DEL_CHANNELS = ("PtfmSurge", "PtfmPitch", "TTDspFA")


@dataclass
class Scores:
    """Per-sample, per-estimator scores.

    Attributes
    ----------
    rmse, rmse_physical : numpy.ndarray
        (S, M, 16) RMSE per state, scaled and physical.
    overall : numpy.ndarray
        (S, M, 3) overall RMSE over the channels of :data:`GROUPS`.
    shares : numpy.ndarray
        (S, M, 16) squared-error shares over the displacement channels (NaN elsewhere).
    ratio : numpy.ndarray
        (S, M) overall RMSE over the measured displacements / the raw measurement's.
    diverged : list of dict
        Estimates no better than the segment mean (:func:`diverged_estimates`).
    psd_band, psd_log, del_ratio : numpy.ndarray
        (S, M, 16, len(BANDS)), (S, M, 16) and (S, M, 16) spectral and fatigue scores
        (:func:`spectral_scores`).
    """

    rmse: np.ndarray
    rmse_physical: np.ndarray
    overall: np.ndarray
    shares: np.ndarray
    ratio: np.ndarray
    diverged: list
    psd_band: np.ndarray
    psd_log: np.ndarray
    del_ratio: np.ndarray


def score(
    est: np.ndarray,
    truth: np.ndarray,
    std: np.ndarray,
    measured: np.ndarray,
    methods: list[str],
    ids: list[str],
) -> Scores:
    """Score the estimates of every estimator (estimator 0 is the raw measurement).

    Parameters
    ----------
    est : numpy.ndarray
        (S, M, T, 16) estimates, scaled.
    truth : numpy.ndarray
        (S, T, 16) true states, scaled.
    std : numpy.ndarray
        (S, 16) scaler standard deviations.
    measured : numpy.ndarray
        (16,) bool, measured states.
    methods, ids : list of str
        Estimator names and sample ids.

    Returns
    -------
    Scores
    """
    n = truth.shape[-1]
    disp, mdisp = np.arange(N_DISP), measured_disp(tuple(np.array(STATES)[measured]))
    groups = (disp, np.arange(n), mdisp)
    # one sample at a time: the metrics' temporaries stay the size of one sample's estimates
    per = [(est[i : i + 1], truth[i : i + 1, None]) for i in range(est.shape[0])]
    r_scaled = np.concatenate([rmse(e, t) for e, t in per])  # (S, M, n)
    r_phys = r_scaled * std[:, None, :]
    overall = np.concatenate(
        [np.stack([overall_rmse(e, t, g) for g in groups], axis=-1) for e, t in per]
    )
    for g, cols in enumerate(groups[:2]):  # the raw measurement covers only what is measured
        if not np.all(measured[cols]):
            overall[:, 0, g] = np.nan
    lost = (np.isnan(est[:, 1:]) & np.isfinite(truth[:, None])).any(axis=2)  # (S, M-1, n)
    r_scaled[:, 1:][lost] = np.nan
    r_phys[:, 1:][lost] = np.nan
    for g, cols in enumerate(groups):
        overall[:, 1:, g][lost[..., cols].any(axis=-1)] = np.nan
    shares = np.full_like(r_scaled, np.nan)
    shares[..., :N_DISP] = np.concatenate([error_share(e, t, disp) for e, t in per])
    return Scores(
        rmse=r_scaled,
        rmse_physical=r_phys,
        overall=overall,
        shares=shares,
        ratio=ratio_to_measure(overall[..., 2]),
        diverged=diverged_estimates(overall, truth, methods, ids),
        **spectral_scores(est, truth, measured),
    )


def spectral_scores(est: np.ndarray, truth: np.ndarray, measured: np.ndarray) -> dict:
    """PSD band errors, RMS log PSD ratio and DEL ratio of every estimate against the truth.

    The PSD scores cover the 8 displacement channels (:func:`workbench.metrics.psd_errors`,
    bands :data:`~workbench.metrics.BANDS`), the DEL ratio those of :data:`DEL_CHANNELS`
    (:func:`workbench.metrics.damage_equivalent_load`, N_eq = the segment's duration in
    seconds); NaN on the other channels, where an estimate is not finite at every step of
    the segment, and on the channels the raw measurement (estimator 0) does not measure.

    Parameters
    ----------
    est : numpy.ndarray
        (S, M, T, 16) estimates, scaled.
    truth : numpy.ndarray
        (S, T, 16) true states, scaled.
    measured : numpy.ndarray
        (16,) bool, measured states.

    Returns
    -------
    dict of numpy.ndarray
        ``psd_band`` (S, M, 16, len(BANDS)), ``psd_log`` (S, M, 16), ``del_ratio`` (S, M, 16).
    """
    s_, m_, t_, n = est.shape
    band = np.full((s_, m_, n, len(BANDS)), np.nan)
    log, ratio = np.full((s_, m_, n), np.nan), np.full((s_, m_, n), np.nan)
    cols, n_eq = np.array([STATES.index(c) for c in DEL_CHANNELS]), t_ * DT
    for i in range(s_):  # one sample at a time (bounded temporaries)
        e, t = est[i, ..., :N_DISP], truth[i, :, :N_DISP]
        band[i, :, :N_DISP], log[i, :, :N_DISP] = psd_errors(e, t, 1.0 / DT)
        ref = damage_equivalent_load(truth[i][:, cols], n_eq)
        with np.errstate(divide="ignore", invalid="ignore"):
            d = damage_equivalent_load(est[i][..., cols], n_eq) / ref
        ratio[i][:, cols] = np.where(ref > 0, d, np.nan)
    off = ~np.asarray(measured, bool)  # no measurement, nothing to score
    band[:, 0, off], log[:, 0, off], ratio[:, 0, off] = np.nan, np.nan, np.nan
    return {"psd_band": band, "psd_log": log, "del_ratio": ratio}


#: The channel groups of ``rmse_overall``.
GROUPS = ("displacements", "all", "measured")


def measured_disp(measured: tuple[str, ...]) -> np.ndarray:
    """Indices of the measured displacement channels (the basis of Kalman/Measure)."""
    return np.array([i for i in range(N_DISP) if STATES[i] in measured], dtype=int)


def coverage(
    est: np.ndarray, sd: np.ndarray, truth: np.ndarray, measured: np.ndarray
) -> dict[str, np.ndarray]:
    """Fraction of true values inside the estimate's +-2 sigma band (0.954 if consistent).

    Parameters
    ----------
    est, sd : numpy.ndarray
        (S, M, T, 16) estimates and their standard deviations (NaN: none), scaled.
    truth : numpy.ndarray
        (S, T, 16) true states, scaled.
    measured : numpy.ndarray
        (16,) bool, measured states.

    Returns
    -------
    dict of numpy.ndarray
        ``variable``: (S, M, 16) per state; ``overall``: (S, M, 3) over the channels of
        :data:`GROUPS`; NaN where no step has a band.
    """
    out_v, out_g = [], []
    n = truth.shape[-1]
    groups = (
        np.arange(N_DISP),
        np.arange(n),
        measured_disp(tuple(np.array(STATES)[np.asarray(measured, bool)])),
    )
    for i in range(est.shape[0]):  # one sample at a time (bounded temporaries)
        ok = np.isfinite(sd[i]) & np.isfinite(est[i]) & np.isfinite(truth[i, None])
        inside = (np.abs(est[i] - truth[i, None]) <= 2.0 * sd[i]) & ok
        cnt, hit = ok.sum(axis=1), inside.sum(axis=1)  # (M, 16)
        with np.errstate(invalid="ignore", divide="ignore"):
            out_v.append(np.where(cnt > 0, hit / np.maximum(cnt, 1), np.nan))
            g = [hit[:, c].sum(-1) / cnt[:, c].sum(-1) for c in groups]
        out_g.append(np.stack(g, axis=-1))
    return {"variable": np.stack(out_v), "overall": np.stack(out_g)}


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
            if methods[m + 1] in NAIVE and not np.isfinite(o[s_, m]):
                continue  # NaN by design on channels with no sensor (baselines.naive), not lost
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
