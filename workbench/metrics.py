"""Metrics of method.md §8: RMSE per state and overall, error shares, forecast skill.

All functions take arrays with time on the second-to-last axis and states on the last, in the
scaled units of method.md §1 unless said otherwise. Overall RMSE is reported over the 8
displacement channels (the paper's Table 4 "Overall", comparable with its Table 3) and over
all 16 states. Error shares are squared-error shares over the 8 displacement channels (the
paper's "34.6 %" for TTDspFA is not reproducible from its own Table 4, which gives 42.9 %).

Beside the RMSE, what a turbine engineer judges a digital twin by: the error of the estimate's
power per frequency band (:func:`psd_errors`) and its damage-equivalent load from rainflow
counting (:func:`rainflow_cycles`, :func:`damage_equivalent_load`), both against the truth's.
"""

from __future__ import annotations

import numpy as np

from workbench.models.frequency import FrequencyCheck, frequency_check, welch
from workbench.models.linear import predict

__all__ = [
    "BANDS",
    "FrequencyCheck",
    "LOG_BAND",
    "WOHLER_M",
    "band_power",
    "damage_equivalent_load",
    "error_share",
    "forecast_skill",
    "frequency_check",
    "overall_rmse",
    "psd_errors",
    "rainflow_cycles",
    "rmse",
]

#: Frequency bands of :func:`psd_errors` (Hz): the platform resonances (surge/sway ~135 s,
#: pitch/roll ~28 s), the wave-frequency range, and everything above it up to 2 Hz.
BANDS: dict[str, tuple[float, float]] = {
    "low": (0.005, 0.05),
    "wave": (0.05, 0.25),
    "high": (0.25, 2.0),
}
#: Frequencies (Hz) over which :func:`psd_errors` takes the RMS log10 PSD ratio.
LOG_BAND = (0.02, 2.0)
#: Zero-padding factor of the segment periodogram (a grid twice as fine for the band edges).
PSD_PAD = 2
#: Woehler exponent of the damage-equivalent load (welded steel, the tower).
WOHLER_M = 4.0


def rmse(estimate: np.ndarray, truth: np.ndarray) -> np.ndarray:
    """RMSE per state: sqrt(mean_t (x_true - x_est)^2), NaN-aware over time.

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.

    Returns
    -------
    numpy.ndarray
        (..., n).
    """
    err = (np.asarray(estimate) - np.asarray(truth)) ** 2
    cnt = np.isfinite(err).sum(axis=-2)
    tot = np.nansum(err, axis=-2)
    return np.sqrt(np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan))


def overall_rmse(
    estimate: np.ndarray, truth: np.ndarray, channels: np.ndarray | slice
) -> np.ndarray:
    """Overall RMSE over a set of channels: sqrt(mean over time and those channels).

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.
    channels : numpy.ndarray or slice
        Which states (e.g. the 8 displacement channels).

    Returns
    -------
    numpy.ndarray
        (...,); NaN where no channel has a finite value (nothing to average).
    """
    err = (np.asarray(estimate)[..., channels] - np.asarray(truth)[..., channels]) ** 2
    cnt = np.isfinite(err).sum(axis=(-2, -1))
    tot = np.nansum(err, axis=(-2, -1))
    return np.sqrt(np.where(cnt > 0, tot / np.maximum(cnt, 1), np.nan))


def error_share(
    estimate: np.ndarray, truth: np.ndarray, channels: np.ndarray | slice
) -> np.ndarray:
    """Squared-error share of each channel in the total over ``channels``.

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays.
    channels : numpy.ndarray or slice
        Channels over which the shares sum to 1.

    Returns
    -------
    numpy.ndarray
        (..., len(channels)); NaN where the total is zero (an exact estimate has no shares).
    """
    sq = np.nansum(
        (np.asarray(estimate)[..., channels] - np.asarray(truth)[..., channels]) ** 2, axis=-2
    )
    tot = sq.sum(axis=-1, keepdims=True)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(tot > 0, sq / np.where(tot > 0, tot, 1.0), np.nan)


def forecast_skill(
    models: list,
    x_start: np.ndarray,
    inputs: np.ndarray,
    truth: np.ndarray,
    starts: np.ndarray,
    horizons: np.ndarray,
    channels: int | None = None,
) -> np.ndarray:
    """Relative forecast error ||X^ - X||_F / ||X||_F (percent) of free-run forecasts.

    Parameters
    ----------
    models : list
        One :class:`~workbench.models.linear.LinearModel` (at least ``A``, ``B``, ``n``,
        ``m``) per start: the model in force at that step.
    x_start : numpy.ndarray
        (S, n) initial states of the forecasts (the filter's posteriors at the starts).
    inputs : numpy.ndarray
        (T, m) known inputs u_k (drive step k -> k + 1).
    truth : numpy.ndarray
        (T, n) true states.
    starts : numpy.ndarray
        (S,) start steps; each forecast covers start + 1 .. start + max(horizons).
    horizons : numpy.ndarray
        Horizons in steps.
    channels : int, optional
        Score only the first ``channels`` states (a delay-embedded model scores its current
        block, not the delayed copies; default: all).

    Returns
    -------
    numpy.ndarray
        (len(horizons),) mean over starts of the relative error in percent.
    """
    hmax = int(np.max(horizons))
    out = np.zeros((len(starts), len(horizons)))
    with np.errstate(over="ignore", invalid="ignore"):  # unstable models diverge: inf is honest
        for i, (mdl, k) in enumerate(zip(models, starts, strict=True)):
            xs = predict(mdl, x_start[i], inputs[k : k + hmax].T)[:, 1:].T  # (hmax, n)
            ref = truth[k + 1 : k + 1 + hmax]
            if channels is not None:
                xs, ref = xs[:, :channels], ref[:, :channels]
            for j, h in enumerate(horizons):
                d = xs[:h] - ref[:h]
                out[i, j] = 100.0 * np.sqrt(np.sum(d * d)) / np.linalg.norm(ref[:h])
        return out.mean(axis=0)


def psd_errors(
    estimate: np.ndarray,
    truth: np.ndarray,
    fs: float,
    bands: dict[str, tuple[float, float]] = BANDS,
    log_band: tuple[float, float] = LOG_BAND,
) -> tuple[np.ndarray, np.ndarray]:
    """Relative band-power error and RMS log10 PSD ratio of the estimate against the truth.

    The PSD is :func:`~workbench.models.frequency.welch` with one segment, the whole record
    (nperseg = T: Hann window, mean removed), zero-padded :data:`PSD_PAD` times. On a 40 s
    segment its resolution is 1/40 s = 0.025 Hz (the Hann main lobe spans +-0.05 Hz), so the
    low band (0.005-0.05 Hz) holds one or two independent bins, and platform surge (~135 s) is
    a trend of the segment rather than a resolved peak. Shorter Welch segments (20 s, 50 %
    overlap) would average the periodogram's scatter but lose the low band altogether
    (0.05 Hz bins); estimate and truth share the segment, so that scatter largely cancels in
    their ratio. The padding only refines the grid (0.0125 Hz) on which a band is integrated:
    P = df * sum of the PSD over lo <= f < hi.

    Parameters
    ----------
    estimate, truth : numpy.ndarray
        (..., T, n) arrays (broadcast against each other).
    fs : float
        Sampling frequency, Hz.
    bands : dict of (float, float)
        Band name to (lo, hi) in Hz (default :data:`BANDS`).
    log_band : (float, float)
        Frequencies (Hz) of the RMS log10 ratio (default :data:`LOG_BAND`).

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        (..., n, len(bands)) (P_est - P_truth) / P_truth per band, and (..., n) the RMS over
        the grid frequencies lo <= f < hi of ``log_band`` of log10(PSD_est / PSD_truth); NaN
        where either series is not finite at every step, the truth has no power there, or
        the band holds no bin of the unpadded periodogram (f = k / T, k >= 1: narrower than
        the resolution, as the low band on a segment of 20 s or less).
    """
    est, tru = np.asarray(estimate, float), np.asarray(truth, float)
    ok = np.isfinite(est).all(axis=-2) & np.isfinite(tru).all(axis=-2)  # (..., n)
    f, p_est = _segment_psd(est, fs)
    _, p_tru = _segment_psd(tru, fs)  # once, not once per estimate it broadcasts against
    pb_est, pb_tru = _band_power(f, p_est, bands), _band_power(f, p_tru, bands)
    native = f[PSD_PAD::PSD_PAD]  # the unpadded bins k / T, k >= 1
    resolved = np.array([np.any((native >= lo) & (native < hi)) for lo, hi in bands.values()])
    sel = slice(*np.searchsorted(f, log_band, side="left"))  # log_band[0] <= f < log_band[1]
    with np.errstate(divide="ignore", invalid="ignore"):
        good = ok[..., None] & (pb_tru > 0) & resolved
        band = np.where(good, (pb_est - pb_tru) / pb_tru, np.nan)
        log_rms = np.sqrt(np.mean(np.log10(p_est[..., sel] / p_tru[..., sel]) ** 2, axis=-1))
    return band, np.where(ok & np.isfinite(log_rms), log_rms, np.nan)


def band_power(
    x: np.ndarray, fs: float, bands: dict[str, tuple[float, float]] = BANDS
) -> np.ndarray:
    """Power of each channel per frequency band: the band integral of the segment's PSD.

    The periodogram of :func:`psd_errors` (one Hann segment, the whole record, zero-padded),
    integrated as df * sum over lo <= f < hi; in the units of ``x`` squared.

    Parameters
    ----------
    x : numpy.ndarray
        (..., T, n) series, time on the second-to-last axis.
    fs : float
        Sampling frequency, Hz.
    bands : dict of (float, float)
        Band name to (lo, hi) in Hz (default :data:`BANDS`).

    Returns
    -------
    numpy.ndarray
        (..., n, len(bands)); NaN where a series is not finite at every step.
    """
    x = np.asarray(x, float)
    ok = np.isfinite(x).all(axis=-2)
    return np.where(ok[..., None], _band_power(*_segment_psd(x, fs), bands), np.nan)


def _segment_psd(x: np.ndarray, fs: float) -> tuple[np.ndarray, np.ndarray]:
    """(..., n, F) periodogram of each (..., T, n) channel: one Hann segment, zero-padded."""
    n_t = x.shape[-2]
    fin = np.isfinite(x)
    xt = np.swapaxes(x if fin.all() else np.where(fin, x, 0.0), -1, -2)  # not finite: masked
    return welch(np.ascontiguousarray(xt), fs, nperseg=n_t, nfft=PSD_PAD * n_t)


def _band_power(f: np.ndarray, p: np.ndarray, bands: dict) -> np.ndarray:
    """(..., B) band integrals df * sum(PSD) over lo <= f < hi of a (..., F) PSD."""
    df = f[1] - f[0]
    cut = [np.searchsorted(f, b, side="left") for b in bands.values()]  # f is increasing
    return np.stack([p[..., i:j].sum(-1) * df for i, j in cut], -1)


def rainflow_cycles(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rainflow counting of one series (ASTM E1049, four-point method): cycles and residue.

    On the turning points of the series (repeated values merged, first and last points kept),
    four consecutive points a, b, c, d with |b - c| <= |a - b| and |b - c| <= |c - d| close a
    full cycle of range |b - c|; b and c are removed and the count goes on until no four
    points close one. What is left, the residue, holds the half cycles: each range between
    consecutive residue points counts 0.5 (the ASTM E1049 count of an unclosed range).

    Parameters
    ----------
    x : numpy.ndarray
        (T,) finite series.

    Returns
    -------
    (numpy.ndarray, numpy.ndarray)
        Ranges of the full cycles (in no particular order), and the residue's turning points
        in time order.
    """
    ranges, _, res, _ = _four_point(_reversals(np.asarray(x, float)[None]))
    return ranges, res[:-1]  # without the row separator


def damage_equivalent_load(x: np.ndarray, n_eq: float, m: float = WOHLER_M) -> np.ndarray:
    """Damage-equivalent load per channel: (sum_i n_i S_i^m / N_eq)^(1/m), by rainflow.

    S_i are the ranges of :func:`rainflow_cycles`, n_i = 1 for a full cycle and 0.5 for a half
    cycle of the residue: the range of the constant-amplitude load that does the same
    Palmgren-Miner damage in ``n_eq`` cycles (N_eq = the record's duration in seconds: a
    1 Hz equivalent load, pCrunch's convention).

    Parameters
    ----------
    x : numpy.ndarray
        (..., T, n) series, time on the second-to-last axis.
    n_eq : float
        Number of equivalent cycles.
    m : float
        Woehler (S-N curve) exponent (default :data:`WOHLER_M`).

    Returns
    -------
    numpy.ndarray
        (..., n) in the units of ``x``; NaN where a series is not finite at every step.
    """
    x = np.asarray(x, float)
    rows = np.moveaxis(x, -2, -1).reshape(-1, x.shape[-2])
    ok = np.isfinite(rows).all(axis=1)
    dmg = np.full(rows.shape[0], np.nan)
    if ok.any():
        dmg[ok] = _damage(rows[ok], m)
    return ((dmg / n_eq) ** (1.0 / m)).reshape(x.shape[:-2] + x.shape[-1:])


def _damage(rows: np.ndarray, m: float) -> np.ndarray:
    """(B,) sum_i n_i S_i^m of each (B, T) row: full cycles and the residue's half cycles."""
    rev = _reversals(rows)
    ranges, at, res, res_at = _four_point(rev)
    sep = np.isnan(rev)
    row = np.cumsum(sep) - sep  # row of each turning point
    half = np.abs(np.diff(res))  # NaN across a row separator
    ok = np.isfinite(half)
    n = rows.shape[0]
    return np.bincount(row[at], _power(ranges, m), minlength=n) + 0.5 * np.bincount(
        row[res_at[1:][ok]], _power(half[ok], m), minlength=n
    )


def _power(x: np.ndarray, m: float) -> np.ndarray:
    """x**m, by repeated products for a small whole m (``x ** 4.0`` is ~30 times slower)."""
    if m != int(m) or not 1 <= m <= 8:
        return x**m
    out = x.copy()
    for _ in range(int(m) - 1):
        out *= x
    return out


def _reversals(rows: np.ndarray) -> np.ndarray:
    """Turning points of each (B, T) row, flat in row order, each row ended by a NaN.

    A repeated value is one point; the first and last points of a row are kept.
    """
    flat = np.concatenate([rows, np.full((rows.shape[0], 1), np.nan)], axis=1).ravel()
    v = flat[np.r_[True, flat[1:] != flat[:-1]]]  # NaN != NaN: separators stay
    if v.size < 3:
        return v
    with np.errstate(invalid="ignore"):
        turn = ~((v[1:-1] - v[:-2]) * (v[2:] - v[1:-1]) >= 0)  # next to a NaN: an end point
    return v[np.r_[True, turn, True]]


def _four_point(r: np.ndarray) -> tuple[np.ndarray, ...]:
    """Four-point rainflow of flat turning points (rows separated by NaN), all rows at once.

    Every closing window is found at once and the first of each run of overlapping ones is
    removed, round after round; removing a closed pair keeps every other closing window
    closing, so the cycles are those of the sequential count (a window across a separator
    never closes: NaN compares false). Returns the full cycles' ranges and the index in ``r``
    of each one's first point, and the residue with the index of each of its points.
    """
    ranges, at = [], []
    pos = np.arange(r.size)
    while r.size >= 4:
        d = np.abs(np.diff(r))
        bc = d[1:-1]
        with np.errstate(invalid="ignore"):
            close = (bc <= d[:-2]) & (bc <= d[2:])
        idx = np.flatnonzero(close & ~np.r_[False, close[:-1]])
        if idx.size == 0:
            break
        ranges.append(bc[idx])
        at.append(pos[idx + 1])
        keep = np.ones(r.size, bool)
        keep[idx + 1] = keep[idx + 2] = False
        r, pos = r[keep], pos[keep]
    if not ranges:
        return np.zeros(0), np.zeros(0, int), r, pos
    return np.concatenate(ranges), np.concatenate(at), r, pos
