"""KF / STF / Sage–Husa / ASTKF engine and RTS smoother (filters issue, points 1-3)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from filterpy.kalman import rts_smoother as filterpy_rts
from scipy.stats import chi2

from workbench.errors import ConfigError
from workbench.filters import PRESETS, FilterSettings, rts_smooth, run_filters
from workbench.filters.settings import preset
from workbench.models.source import FixedModel


def system(n=4, m=1, seed=0, rho=0.97):
    rng = np.random.default_rng(seed)
    a = rng.standard_normal((n, n))
    a = rho * a / np.max(np.abs(np.linalg.eigvals(a)))
    b = rng.standard_normal((n, m))
    return a, b


def simulate(a, b, q, r, steps, seed=1, h=None):
    rng = np.random.default_rng(seed)
    n, m = b.shape
    h = np.eye(n) if h is None else h
    x = np.zeros((steps, n))
    u = rng.standard_normal((steps, m))
    lq = np.linalg.cholesky(q)
    lr = np.linalg.cholesky(r)
    for k in range(1, steps):
        x[k] = a @ x[k - 1] + b @ u[k - 1] + lq @ rng.standard_normal(n)
    y = x @ h.T + rng.standard_normal((steps, h.shape[0])) @ lr.T
    return x, y, u


def run_one(y, u, a, b, q, r, settings, h=None, x0=None, p0=None, store=False):
    n = a.shape[0]
    h = np.eye(n) if h is None else h
    res = run_filters(
        y[None],
        u[None],
        h,
        [settings],
        FixedModel(a, b),
        x0=(np.zeros(n) if x0 is None else x0)[None],
        p0=(np.eye(n) if p0 is None else p0)[None],
        q0=q[None],
        r0=r[None],
        start=1,
        dt=0.025,
        store_cov=np.array([store]),
    )
    return res


def test_kf_equals_filterpy_step_by_step():
    a, b = system(n=5, m=2)
    q = 0.01 * np.eye(5)
    r = np.diag([0.2, 0.3, 0.1, 0.5, 0.2])
    h = np.random.default_rng(3).standard_normal((3, 5))  # partial, mixed observation
    x, y, u = simulate(a, b, q, r[:3, :3], 300, h=h)
    res = run_one(y, u, a, b, q, r[:3, :3], PRESETS["kf"], h=h, store=True)
    kf = KalmanFilter(dim_x=5, dim_z=3, dim_u=2)
    kf.F, kf.B, kf.H, kf.Q, kf.R = a, b, h, q, r[:3, :3]
    kf.x, kf.P = np.zeros(5), np.eye(5)
    for k in range(1, 300):
        kf.predict(u=u[k - 1])
        np.testing.assert_allclose(res.x_prior[0, k], kf.x, rtol=1e-10, atol=1e-12)
        kf.update(y[k])
        np.testing.assert_allclose(res.x_post[0, k], kf.x, rtol=1e-10, atol=1e-12)
        np.testing.assert_allclose(res.P_post[0, k], kf.P, rtol=1e-10, atol=1e-12)


def test_nis_inside_its_95_percent_band_with_known_noise():
    a, b = system(n=4)
    q = 0.05 * np.eye(4)
    r = 0.2 * np.eye(4)
    _, y, u = simulate(a, b, q, r, 20_000, seed=7)
    res = run_one(y, u, a, b, q, r, PRESETS["kf"])
    nis = res.nis[0, 100:]
    dof = 4 * nis.size
    lo, hi = chi2.ppf([0.025, 0.975], dof) / nis.size
    assert lo <= nis.mean() <= hi, (nis.mean(), lo, hi)


def test_missing_rows_are_skipped_exactly():
    a, b = system(n=4)
    q, r = 0.05 * np.eye(4), 0.2 * np.eye(4)
    _, y, u = simulate(a, b, q, r, 200)
    ym = y.copy()
    ym[50, 2] = np.nan
    full = run_one(ym, u, a, b, q, r, PRESETS["kf"], store=True)
    # reference: the same step with only the observed rows of H and R
    kf = KalmanFilter(dim_x=4, dim_z=3, dim_u=1)
    kf.F, kf.B, kf.Q = a, b, q
    kf.x, kf.P = full.x_post[0, 49], full.P_post[0, 49]
    keep = [0, 1, 3]
    kf.H, kf.R = np.eye(4)[keep], r[np.ix_(keep, keep)]
    kf.predict(u=u[49])
    kf.update(y[50, keep])
    np.testing.assert_allclose(full.x_post[0, 50], kf.x, atol=1e-12)
    np.testing.assert_allclose(full.P_post[0, 50], kf.P, atol=1e-12)
    assert full.n_obs[0, 50] == 3


def test_all_parts_off_equals_the_kf_exactly():
    a, b = system(n=4)
    q, r = 0.05 * np.eye(4), 0.2 * np.eye(4)
    _, y, u = simulate(a, b, q, r, 500)
    off = FilterSettings(name="off", fading=False, adapt_q=False, adapt_r=False)
    r1 = run_one(y, u, a, b, q, r, off)
    r2 = run_one(y, u, a, b, q, r, PRESETS["kf"])
    np.testing.assert_array_equal(r1.x_post, r2.x_post)


def test_strong_tracking_recovers_faster_after_an_abrupt_change():
    a, b = system(n=4, seed=2)
    a2, _ = system(n=4, seed=5)  # the true system switches at step 1000
    q, r = 1e-3 * np.eye(4), 0.2 * np.eye(4)
    rng = np.random.default_rng(11)
    steps = 2000
    x = np.zeros((steps, 4))
    u = rng.standard_normal((steps, 1))
    for k in range(1, steps):
        ak = a if k < 1000 else a2
        x[k] = ak @ x[k - 1] + b @ u[k - 1] + np.sqrt(1e-3) * rng.standard_normal(4)
    y = x + np.sqrt(0.2) * rng.standard_normal(x.shape)
    kf = run_one(y, u, a, b, q, r, PRESETS["kf"])
    stf = run_one(y, u, a, b, q, r, PRESETS["stf"])
    err = lambda res: np.sqrt(((res.x_post[0, 1000:1300] - x[1000:1300]) ** 2).mean())  # noqa: E731
    assert err(stf) < 0.8 * err(kf), (err(stf), err(kf))
    assert stf.lam[0, 1000:1300].max() > 1.5


def test_sage_husa_estimates_a_true_r_within_20_percent():
    a, b = system(n=3, seed=4)
    q = 0.02 * np.eye(3)
    r_true = np.diag([0.1, 0.3, 0.6])
    _, y, u = simulate(a, b, q, r_true, 30_000, seed=9)
    s = FilterSettings(name="r", fading=False, adapt_q=False, adapt_r=True, alpha=0.002)
    res = run_one(y, u, a, b, q, 2 * r_true, s)
    est = np.diag(res.R_final[0])
    assert np.all(np.abs(est / np.diag(r_true) - 1) < 0.2), est


@pytest.mark.slow
def test_covariances_stay_symmetric_psd_and_finite_under_outliers_and_dropouts():
    # 100 000 filter steps: four runs of 25 000 in one batch, each with its own outliers
    # (1 % of the values, 10 sigma), 75 gaps of 1-40 steps and one total dropout
    a, b = system(n=4, seed=6)
    q, r = 0.01 * np.eye(4), 0.2 * np.eye(4)
    runs, steps = 4, 25_000
    rng = np.random.default_rng(14)
    ys, us = [], []
    for i in range(runs):
        _, y, u = simulate(a, b, q, r, steps, seed=13 + i)
        out = rng.random(y.shape) < 0.01
        y[out] += 10 * np.sqrt(0.2) * rng.choice([-1, 1], out.sum())
        for start in rng.integers(0, steps - 50, 75):
            y[start : start + rng.integers(1, 40), rng.integers(0, 4)] = np.nan
        y[1000 + 5000 * i : 1100 + 5000 * i] = np.nan  # a total dropout
        ys.append(y)
        us.append(u)
    s = FilterSettings(name="all", fading=True, adapt_q=True, adapt_r=True, alpha=0.05)
    res = run_filters(
        np.stack(ys),
        np.stack(us),
        np.eye(4),
        [s] * runs,
        FixedModel(a, b),
        x0=np.zeros((runs, 4)),
        p0=np.stack([np.eye(4)] * runs),
        q0=np.stack([q] * runs),
        r0=np.stack([r] * runs),
        start=1,
        dt=0.025,
    )
    for i in range(runs):
        for mat in (res.Q_final[i], res.R_final[i], res.P_final[i]):
            assert np.all(np.isfinite(mat))
            np.testing.assert_allclose(mat, mat.T, atol=1e-12)
            assert np.linalg.eigvalsh(mat).min() >= 0
        assert np.all(np.isfinite(res.x_post[i, 1:]))
        assert res.counters["psd_q"][i] + res.counters["psd_r"][i] > 0  # the safeguard fired


def test_rts_smoother_equals_filterpy():
    a, b = system(n=4, m=1, seed=8)
    b = np.zeros_like(b)  # filterpy's rts_smoother has no input term
    q, r = 0.05 * np.eye(4), 0.2 * np.eye(4)
    _, y, u = simulate(a, b, q, r, 200, seed=2)
    res = run_one(y, u, a, b, q, r, PRESETS["kf"], store=True)
    xs, _ = rts_smooth(res.x_post, res.x_prior, res.P_post, res.P_prior, res.A_used, start=1)
    t = 199
    xs_ref, _, _, _ = filterpy_rts(res.x_post[0, 1:], res.P_post[0, 1:], [a] * t, [q] * t)
    np.testing.assert_allclose(xs[0, 1:], xs_ref, rtol=1e-9, atol=1e-11)


def test_presets_and_bad_settings():
    assert set(PRESETS) == {"kf", "stf", "sage_husa", "astkf", "adaptive"}
    with pytest.raises(ConfigError, match="replaces the fading factor"):
        preset("adaptive", fading=True)
    with pytest.raises(ConfigError, match="scale_min <= 1 <= scale_max"):
        preset("adaptive", scale_min=2.0)
    assert preset("astkf", alpha=0.02).alpha == 0.02
    with pytest.raises(ConfigError, match="alpha must be in"):
        FilterSettings(alpha=2.0)
    with pytest.raises(ConfigError, match="rho must be in"):
        FilterSettings(rho=0.0)
    with pytest.raises(ConfigError, match="unknown filter"):
        preset("ekf")


def test_a_correctly_specified_kf_covers_95_percent_and_its_nees_is_chi_square():
    a, b = system(n=4, m=1, seed=3)
    q, r = 0.05 * np.eye(4), 0.2 * np.eye(4)
    x, y, u = simulate(a, b, q, r, 20_000, seed=5)
    # two runs on the same record in one batch: told the true Q, and a 10 times smaller one
    res = run_filters(
        y[None],
        u[None],
        np.eye(4),
        [PRESETS["kf"]] * 2,
        FixedModel(a, b),
        x0=np.zeros((2, 4)),
        p0=np.stack([np.eye(4)] * 2),
        q0=np.stack([q, 0.1 * q]),
        r0=np.stack([r] * 2),
        start=1,
        dt=0.025,
        rows=np.zeros(2, int),
        truth=x[None],
    )

    def kf(i):
        # index j of the per-step outputs is step j (first = start - 1); skip the transient
        err, sd = x[200:] - res.x_post[i, 200:], np.sqrt(res.p_diag[i, 200:])
        return np.mean(np.abs(err) <= 2 * sd), res.nees[i, 200:]

    cover, nees = kf(0)
    assert abs(cover - 0.954) < 0.03, cover
    assert abs(nees.mean() / 4 - 1) < 0.05  # chi-square with 4 degrees of freedom
    assert abs(np.mean(nees > chi2.ppf(0.95, 4)) - 0.05) < 0.01
    # the same filter told a 10 times smaller Q is over-confident: coverage falls, NEES rises
    cover, nees = kf(1)
    assert cover < 0.9 and np.mean(nees) / 4 > 1.5
