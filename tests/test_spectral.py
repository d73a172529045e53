"""Spectral and fatigue scores: band powers, PSD band errors, rainflow counting, DEL ratios."""

from __future__ import annotations

from collections import Counter

import numpy as np
import pytest

from workbench.data import DT, STATES
from workbench.estimate.scores import DEL_CHANNELS, spectral_scores
from workbench.metrics import (
    BANDS,
    band_power,
    damage_equivalent_load,
    psd_errors,
    rainflow_cycles,
)
from workbench.models.frequency import welch

FS = 1.0 / DT
BAND = list(BANDS)


def broadband(n: int, seed: int = 0) -> np.ndarray:
    """(n,) a wave-frequency swell, a 0.6 Hz component and a little white noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(n) * DT
    return (
        np.sin(2 * np.pi * 0.1 * t)
        + 0.3 * np.sin(2 * np.pi * 0.6 * t + 1.0)
        + 0.05 * rng.normal(size=n)
    )


def test_welch_takes_leading_axes():
    x = np.random.default_rng(3).normal(size=(3, 2, 1000))
    f, p = welch(x, FS, nperseg=256, nfft=512)
    assert p.shape == (3, 2, f.size)
    for i, j in np.ndindex(3, 2):
        np.testing.assert_allclose(p[i, j], welch(x[i, j], FS, 256, 512)[1], rtol=1e-12)


@pytest.mark.parametrize(
    "freq,seconds,band", [(0.02, 400.0, "low"), (0.1, 40.0, "wave"), (1.0, 40.0, "high")]
)
def test_the_power_of_a_sinusoid_lands_in_its_band(freq, seconds, band):
    t = np.arange(int(seconds * FS)) * DT
    x = 2.0 * np.sin(2 * np.pi * freq * t + 0.3)
    p = band_power(x[:, None], FS)[0]  # (bands,)
    # the variance A^2 / 2 = 2, all of it in the band of the frequency
    assert p[BAND.index(band)] == pytest.approx(2.0, rel=0.03)
    assert np.delete(p, BAND.index(band)).sum() < 0.01 * p.sum()


def test_the_low_band_is_unresolved_on_a_short_segment():
    x = broadband(400)[:, None]  # 10 s: bins 0.1 Hz apart, none in 0.005-0.05 Hz
    err, _ = psd_errors(1.1 * x, x, FS)
    assert np.isnan(err[0, BAND.index("low")])
    np.testing.assert_allclose(err[0, 1:], 1.21 - 1)  # power scales with the square


def synthetic(n_samples=2, n_est=3, steps=1600, seed=0):
    """(S, T, 16) truth and (S, M, T, 16) estimates equal to it."""
    truth = np.stack(
        [
            np.stack([broadband(steps, seed + 16 * s + c) for c in range(16)], -1)
            for s in range(n_samples)
        ]
    )
    return truth, np.repeat(truth[:, None], n_est, axis=1)


def test_an_exact_estimate_has_no_spectral_error_and_the_truths_fatigue_load():
    truth, est = synthetic()
    sc = spectral_scores(est, truth, np.ones(16, bool))
    disp = slice(0, 8)
    np.testing.assert_allclose(sc["psd_band"][:, :, disp], 0.0, atol=1e-12)
    np.testing.assert_allclose(sc["psd_log"][:, :, disp], 0.0, atol=1e-12)
    cols = [STATES.index(c) for c in DEL_CHANNELS]
    np.testing.assert_allclose(sc["del_ratio"][..., cols], 1.0, rtol=1e-12)
    # velocities get no PSD score, channels outside DEL_CHANNELS no DEL ratio
    assert np.isnan(sc["psd_band"][:, :, 8:]).all() and np.isnan(sc["psd_log"][:, :, 8:]).all()
    assert np.isnan(np.delete(sc["del_ratio"], cols, axis=-1)).all()


def test_an_estimate_that_is_not_a_number_or_a_channel_unmeasured_gets_nan():
    truth, est = synthetic()
    measured = np.ones(16, bool)
    k = STATES.index("TTDspFA")
    measured[k] = False  # the raw measurement's column stays finite: NaN all the same
    est[1, 2, 700, k] = np.nan  # estimator 2 lost on sample 1
    sc = spectral_scores(est, truth, measured)
    for name in ("psd_band", "psd_log", "del_ratio"):
        a = sc[name]
        assert np.isnan(a[:, 0, k]).all() and np.isnan(a[1, 2, k]).all(), name
        assert np.isfinite(a[0, 1:, k]).all() and np.isfinite(a[1, 1, k]).all(), name


def test_a_smoothed_estimate_underestimates_the_fatigue_load_and_the_high_band():
    x = broadband(1600)[:, None]
    smooth = np.convolve(x[:, 0], np.ones(40) / 40, mode="same")[:, None]  # 1 s moving mean
    err, _ = psd_errors(smooth, x, FS)
    assert err[0, BAND.index("high")] < -0.5  # the 0.6 Hz component and the noise are gone
    assert abs(err[0, BAND.index("wave")]) < 0.1  # the swell is kept
    ratio = damage_equivalent_load(smooth, 40.0) / damage_equivalent_load(x, 40.0)
    assert ratio[0] < 0.9


def test_rainflow_counts_the_astm_e1049_example():
    # ASTM E1049-85 (2017), Fig. 6 / X1: ranges 3 (0.5), 4 (1.5), 6 (0.5), 8 (1.0), 9 (0.5)
    full, residue = rainflow_cycles(np.array([-2, 1, -3, 5, -1, 3, -4, 4, -2.0]))
    counts = Counter({float(r): 1.0 for r in full})
    for r in np.abs(np.diff(residue)):
        counts[float(r)] += 0.5
    assert counts == {3.0: 0.5, 4.0: 1.5, 6.0: 0.5, 8.0: 1.0, 9.0: 0.5}


def test_a_sine_is_one_cycle_of_range_2a_per_period():
    periods, amp = 7, 1.5
    t = np.arange(periods * 40 + 1) * DT  # 1 Hz: 40 samples a period, peak to peak
    x = amp * np.cos(2 * np.pi * t)
    full, residue = rainflow_cycles(x)
    ranges = np.r_[full, np.abs(np.diff(residue))]
    np.testing.assert_allclose(ranges, 2 * amp, rtol=1e-12)
    assert full.size + 0.5 * (residue.size - 1) == periods
    # N_eq = the number of periods: the DEL is the range itself, whatever m
    for m in (3.0, 4.0, 10.0):
        dl = damage_equivalent_load(x[:, None], periods, m)[0]
        assert dl == pytest.approx(2 * amp, rel=1e-12)


def test_the_del_is_nan_for_a_series_that_is_not_finite():
    x = np.stack([broadband(500), broadband(500, 1)], -1)
    x[10, 1] = np.inf
    dl = damage_equivalent_load(x, 12.5)
    assert np.isfinite(dl[0]) and np.isnan(dl[1])


def _sorted_ranges(cycles: np.ndarray) -> np.ndarray:
    return np.sort(np.abs(cycles[:, 1] - cycles[:, 0])) if cycles.size else np.zeros(0)


@pytest.mark.parametrize("seed", range(6))
def test_rainflow_equals_fatpack_on_random_signals(seed):
    fatpack = pytest.importorskip("fatpack", reason="fatpack (a pCrunch dependency) is absent")
    rng = np.random.default_rng(seed)
    # integer levels 0..64 with repeats: fatpack's 64 load classes are then exact
    y = rng.integers(0, 65, 3000).astype(float)
    y[:2] = 0.0, 64.0
    full, residue = rainflow_cycles(y)
    cycles, fp_residue = fatpack.find_rainflow_cycles(fatpack.find_reversals(y, k=64)[0])
    np.testing.assert_array_equal(np.sort(full), _sorted_ranges(cycles))
    np.testing.assert_array_equal(residue, fp_residue)
    # with fatpack's residue processing (the residue closed on itself) its ranges are ours
    closed, _ = rainflow_cycles(fatpack.concatenate_reversals(residue, residue))
    np.testing.assert_array_equal(
        np.sort(np.r_[full, closed]), np.sort(fatpack.find_rainflow_ranges(y, k=64))
    )
    # real values: every point a turning point (alternating steps), fatpack counts them as is
    z = np.cumsum(np.abs(rng.normal(size=2001)) * (-1.0) ** np.arange(2001))
    full, residue = rainflow_cycles(z)
    cycles, fp_residue = fatpack.find_rainflow_cycles(z)
    np.testing.assert_array_equal(np.sort(full), _sorted_ranges(cycles))
    np.testing.assert_array_equal(residue, fp_residue)


def test_the_del_agrees_with_pcrunch():
    pytest.importorskip("pCrunch", reason="pCrunch (a dev extra) is absent")
    from pCrunch.fatigue import FatigueParams

    rng = np.random.default_rng(1)
    n = 20000
    y = np.convolve(rng.normal(size=n + 39), np.ones(40) / 40, "valid") + 0.02 * rng.normal(size=n)
    ours = damage_equivalent_load(y[:, None], n * DT)[0]
    # pCrunch classifies into 256 load levels and closes the residue (we count it as halves)
    theirs = FatigueParams(slope=4.0).compute_del(y, n * DT, bins=2000)
    assert ours == pytest.approx(theirs, rel=0.01)


@pytest.fixture(scope="module")
def s5():
    from workbench.estimate import EstimationConfig, estimate

    return estimate("S5", EstimationConfig(segment_s=10.0, keep_series=False))


def test_an_estimation_result_holds_the_spectral_and_fatigue_scores(s5):
    assert s5["psd_band_error"].dims == ("sample", "estimator", "variable", "band")
    for name in ("psd_log_error", "del_ratio"):
        assert s5[name].dims == ("sample", "estimator", "variable")
    assert list(s5["band"].values) == BAND and s5["band_lo"].attrs["units"] == "Hz"
    np.testing.assert_array_equal(s5["band_lo"], [lo for lo, _ in BANDS.values()])
    np.testing.assert_array_equal(s5["band_hi"], [hi for _, hi in BANDS.values()])
    attrs = s5["del_ratio"].attrs
    assert attrs["wohler_exponent"] == 4.0 and attrs["equivalent_cycles"] == pytest.approx(10.0)
    kf = {"sample": "S5", "estimator": "kf"}
    disp = [v for v in STATES if not v.endswith("_dot")]
    err = s5["psd_band_error"].sel(kf).sel(variable=disp)
    assert np.isfinite(err.sel(band=["wave", "high"])).all()
    assert np.isnan(err.sel(band="low")).all()  # 10 s: the low band is below the resolution
    assert np.isfinite(s5["psd_log_error"].sel(kf).sel(variable=disp)).all()
    ratio = s5["del_ratio"].sel(kf).sel(variable=list(DEL_CHANNELS))
    assert np.isfinite(ratio).all() and (ratio > 0).all()
    # the raw measurement is scored too: its sensor noise adds cycles, the filter removes most
    meas = s5["del_ratio"].sel(sample="S5", estimator="measure").sel(variable=list(DEL_CHANNELS))
    assert (meas > 1).all() and (abs(ratio - 1) < abs(meas - 1)).all()


def test_the_report_table_reads_the_scores_back(s5, tmp_path):
    from workbench.errors import DataError
    from workbench.report.inputs import load_inputs
    from workbench.report.spectral import spectral_table

    s5.to_netcdf(tmp_path / "result.nc")
    t = spectral_table(load_inputs([tmp_path / "result.nc"]))
    assert t.name == "spectral" and len(t.columns) == 1 + len(BANDS) + len(DEL_CHANNELS)
    assert len(t.rows) == s5.sizes["estimator"] and t.rows[0][0] == "Measure"
    kf = next(r for r in t.rows if r[0] == "KF")
    sel = {"sample": "S5", "estimator": "kf", "variable": "TTDspFA"}
    assert np.isnan(kf[1])  # a 10 s segment does not resolve the low band: an empty cell
    assert kf[2] == pytest.approx(abs(float(s5["psd_band_error"].sel(sel).sel(band="wave"))))
    col = t.columns.index("DEL ratio TTDspFA")
    assert kf[col] == pytest.approx(float(s5["del_ratio"].sel(sel)))
    assert "m = 4," in t.notes and "< 1 = it underestimates" in t.notes
    # results of a version without the scores: the build fails naming the variable
    s5.drop_vars("psd_band_error").to_netcdf(tmp_path / "old.nc")
    with pytest.raises(DataError, match="psd_band_error"):
        spectral_table(load_inputs([tmp_path / "old.nc"]))
