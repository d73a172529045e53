"""Naive baselines: the kinematic KF, the random-walk KF and the causal low-pass."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
import scipy.signal

from workbench.baselines.naive import butterworth2, kinematic_kf, lowpass, random_walk_kf
from workbench.data import SensorModel
from workbench.errors import ConfigError
from workbench.estimate import BaselineSettings, EstimationConfig, estimate

DT = 0.025


def _noisy(steps=4000, n=2, seed=0):
    rng = np.random.default_rng(seed)
    y = np.cumsum(rng.standard_normal((steps, 2 * n)), axis=0) * 0.01
    return y + 0.3 * rng.standard_normal(y.shape)


def test_kinematic_kf_with_position_only_reaches_the_alpha_beta_gain():
    # position measured, rate never: the steady gain of the constant-velocity KF with the
    # discrete white-noise acceleration model is Kalata's (1984) alpha-beta filter
    q, r = 0.5, 0.2
    y = _noisy(n=1)
    y[:, 1] = np.nan
    _, var = kinematic_kf(y, np.array([r, 1.0]), np.zeros(2), np.ones(2), DT, q)
    sigma_a = np.sqrt(q / DT)  # var(a) = q sigma_v^2 / dt with sigma_v = 1
    lam = sigma_a * DT**2 / np.sqrt(r)
    root = np.sqrt(lam**2 + 8 * lam)
    alpha = -(lam**2 + 8 * lam - (lam + 4) * root) / 8
    beta = (lam**2 + 4 * lam - lam * root) / 4
    assert var[-1, 0] == pytest.approx(alpha * r, rel=1e-9)  # P = alpha R at the steady state
    # the rate's steady variance of the alpha-beta filter
    assert var[-1, 1] == pytest.approx(beta * (2 * alpha - beta) / (2 * (1 - alpha)) * r / DT**2)


def test_kinematic_kf_with_both_measured_reaches_the_riccati_solution():
    q, r = np.array([2.0, 0.3]), np.array([0.1, 0.4, 0.2, 0.3])  # two DOFs, scaled units
    mean, std = np.array([0.0, 0.0, 0.1, -0.2]), np.array([1.0, 2.0, 0.5, 3.0])
    y = _noisy(n=2)
    for i, qi in enumerate(q):
        _, var = kinematic_kf(y, r, mean, std, DT, qi)
        c = DT * std[2:] / std[:2]
        for d in range(2):
            f = np.array([[1.0, c[d]], [0.0, 1.0]])
            qm = qi * DT * np.array([[c[d] ** 2 / 4, c[d] / 2], [c[d] / 2, 1.0]])
            rm = np.diag([r[d], r[2 + d]])
            prior = scipy.linalg.solve_discrete_are(f.T, np.eye(2), qm, rm)
            post = prior - prior @ np.linalg.solve(prior + rm, prior)
            np.testing.assert_allclose(var[-1, [d, 2 + d]], np.diag(post), rtol=1e-8), i


def test_random_walk_kf_reaches_its_closed_form_and_leaves_unmeasured_channels_nan():
    q, r = 0.16, 0.25
    y = _noisy(n=1)
    y[:, 1] = np.nan
    est, var = random_walk_kf(y, np.array([r, r]), DT, q)
    qq = q * DT
    prior = (qq + np.sqrt(qq**2 + 4 * qq * r)) / 2
    assert var[-1, 0] == pytest.approx(prior * r / (prior + r), rel=1e-10)
    assert np.isnan(est[:, 1]).all()


def test_butterworth_and_low_pass_equal_scipy():
    for fc in (0.3, 1.25, 7.0):
        b, a = butterworth2(fc, DT)
        b_ref, a_ref = scipy.signal.butter(2, fc, fs=1 / DT)
        np.testing.assert_allclose(b, b_ref, rtol=1e-12)
        np.testing.assert_allclose(a, a_ref, rtol=1e-12, atol=1e-15)
    y = _noisy(n=2)
    out = lowpass(y, DT, 1.25)
    b, a = scipy.signal.butter(2, 1.25, fs=1 / DT)
    for j in range(y.shape[1]):
        zi = scipy.signal.lfilter_zi(b, a) * y[0, j]
        ref, _ = scipy.signal.lfilter(b, a, y[:, j], zi=zi)
        np.testing.assert_allclose(out[:, j], ref, rtol=1e-9, atol=1e-12)
    with pytest.raises(ConfigError, match="cut-off"):
        butterworth2(25.0, DT)


def test_the_baselines_are_causal():
    y = _noisy(n=2)
    cut = y.copy()
    cut[3000:] = 5.0  # a different future
    r, m, s = np.full(4, 0.1), np.zeros(4), np.ones(4)
    for run in (
        lambda z: kinematic_kf(z, r, m, s, DT, 1.0)[0],
        lambda z: random_walk_kf(z, r, DT, 0.16)[0],
        lambda z: lowpass(z, DT, 1.25),
    ):
        np.testing.assert_array_equal(run(y)[:3000], run(cut)[:3000])


def test_every_estimate_carries_the_naive_baselines():
    cfg = EstimationConfig(
        keep_series=False, baseline=BaselineSettings(physics=False), segment_s=10.0
    )
    ds = estimate("S5", cfg)
    ratio = ds["ratio_to_measure"].sel(sample="S5")
    for name in ("kinematic_kf", "random_walk_kf", "lowpass"):
        assert 0 < float(ratio.sel(estimator=name)) < 1, name
    # fusing each displacement with its measured rate is far better than smoothing either
    assert float(ratio.sel(estimator="kinematic_kf")) < 0.5 * float(
        ratio.sel(estimator="random_walk_kf")
    )
    off = estimate("S5", EstimationConfig(keep_series=False, baseline=BaselineSettings.none()))
    assert "kinematic_kf" not in off["estimator"].values
    with pytest.raises(ConfigError, match="baseline.kinematic_q must be a positive number"):
        BaselineSettings(kinematic_q=0.0)


def test_the_kinematic_kf_estimates_unmeasured_rates_under_partial_sensing():
    layout = ("PtfmSurge", "PtfmHeave", "PtfmPitch", "TTDspFA", "RotSpeed")  # no rates
    ds = estimate(
        "S5",
        EstimationConfig(
            protocol="truth",
            keep_series=False,
            baseline=BaselineSettings(physics=False),
            segment_s=10.0,
        ),
        sensors=SensorModel(layout=layout),
    )
    rmse = ds["rmse"].sel(sample="S5", estimator="kinematic_kf")
    assert 0 < float(rmse.sel(variable="PtfmHeave_dot")) < 1.0  # from the heave displacement
    for name in ("kinematic_kf", "random_walk_kf", "lowpass"):  # sway: no sensor at all
        assert np.isnan(ds["rmse"].sel(sample="S5", estimator=name, variable="PtfmSway"))
