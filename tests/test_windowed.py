"""W-DMD: exactness of the fast batched path, causality, refresh policies, constant inputs."""

from __future__ import annotations

import warnings
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
import threadpoolctl
from pydmd import DMDc

from workbench.data import Scaler, input_matrix, load_sample, state_matrix
from workbench.errors import ConfigError
from workbench.models import window_solvers, windowed
from workbench.models.source import ModelStep, RefreshPolicy
from workbench.models.windowed import WindowConfig, WindowedDMDc

DT = 0.025
L = 100


@pytest.fixture(scope="module")
def s5():
    ds = load_sample("S5", history_s=20)
    u = input_matrix(ds)
    out = {}
    for kind in ("measurement", "truth"):
        y = state_matrix(ds, kind)
        out[kind] = (Scaler.fit(y).transform(y).T, Scaler.fit(u).transform(u).T)
    return out


def _reference(x, u, end, rank, method):
    s = end - L + 1
    if method == "proctor":
        d = DMDc(svd_rank=rank, svd_rank_omega=-1)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", UserWarning)
            d.fit(x[:, s : end + 1], u[:, s:end])
        return d.basis @ d.operator.as_numpy_array @ d.basis.T.conj(), d.B
    om = np.vstack([x[:, s:end], u[:, s:end]])
    xp = x[:, s + 1 : end + 1]
    theta = np.linalg.lstsq(om.T, xp.T, rcond=None)[0].T
    uh = np.linalg.svd(xp, full_matrices=False)[0][:, :rank]
    p = uh @ uh.T
    return p @ theta[:, : x.shape[0]] @ p, p @ theta[:, x.shape[0] :]


def _max_rel_error(x, u, rank, method, windows=220):
    w = WindowedDMDc(x, u, WindowConfig(window=L, rank=rank, method=method), DT)
    ends = w.ends()[:windows]
    fast = w.identify(ends)
    cond = w.condition(ends)
    errs = []
    for i, e in enumerate(ends):
        a, b = _reference(x, u, e, rank, method)
        errs.append(
            max(
                np.linalg.norm(fast.A[i] - a) / np.linalg.norm(a),
                np.linalg.norm(fast.B[i] - b) / np.linalg.norm(b),
            )
        )
    return np.array(errs), cond, fast


@pytest.mark.parametrize("method", ["ls", "proctor"])
@pytest.mark.parametrize("rank", [3, 4, 6, 8])
def test_fast_path_equals_per_window_refits(s5, rank, method):
    x, u = s5["measurement"]
    errs, cond, fast = _max_rel_error(x, u, rank, method)
    ok = (cond <= 1e4) & (fast.sigma_gap > 1 + 1e-6)  # exclude sigma_r ~ sigma_(r+1)
    assert ok.sum() >= 200  # at least 200 consecutive well-posed windows were compared
    assert errs[ok].max() < 1e-8, errs[ok].max()


@pytest.mark.parametrize("rank", [3, 6, 8])
def test_ill_conditioned_clean_state_windows_meet_the_documented_tolerance(s5, rank):
    # Clean states: the 16 smooth channels are nearly collinear over 2.5 s (cond ~ 1e10), so
    # any two exact solvers differ by ~cond * eps amplified by the projection. These windows
    # take the SVD path; the documented tolerance is 1e-3 relative (README, performance).
    x, u = s5["truth"]
    errs, cond, fast = _max_rel_error(x, u, rank, "ls", windows=60)
    assert np.all(cond > 1e4) and np.all(np.isinf(fast.cond_omega))
    assert errs.max() < 1e-3, errs.max()


def test_models_are_causal(s5):
    x, u = s5["measurement"]
    w = WindowedDMDc(x, u, WindowConfig(rank=6), DT)
    k = 500
    ends = np.arange(L - 1, k)  # every window ending before step k
    before = w.identify(ends)
    x2 = x.copy()
    x2[:, k:] += 1.0  # change the future from step k on
    after = WindowedDMDc(x2, u, WindowConfig(rank=6), DT).identify(ends)
    np.testing.assert_array_equal(before.A, after.A)


def test_refresh_policies():
    start = 200
    decide = lambda kind, **kw: np.array(  # noqa: E731
        [RefreshPolicy(kind, **kw).tracker(1, 4, start, 0.025).wants(k)[0] for k in range(200, 300)]
    )
    assert decide("every").all()
    every_n = decide("every_n", every_n=40)
    assert list(np.nonzero(every_n)[0]) == [0, 40, 80]
    assert list(np.nonzero(decide("never"))[0]) == [0]  # the first model only
    assert list(RefreshPolicy("every_n", every_n=40).ends(start, 300)) == [199, 239, 279]
    assert list(RefreshPolicy("never").ends(start, 300)) == [199]
    assert RefreshPolicy("threshold").ends(start, 300) is None
    with pytest.raises(ConfigError, match="unknown refresh policy"):
        RefreshPolicy("sometimes")


def test_threshold_policy_refreshes_only_when_the_forecast_error_exceeds_its_threshold():
    # a scalar random walk seen by a model that is right (a = 1) and then wrong (a = 0.5)
    rng = np.random.default_rng(0)
    n_steps, start = 600, 10
    y = np.cumsum(rng.standard_normal(n_steps)) + 50.0
    tr = RefreshPolicy("threshold", horizon_s=0.1, average_s=0.1, calibration_s=2.0).tracker(
        1, 1, start, 0.025, calibration_end=200
    )
    wants = []
    for k in range(start, n_steps - 1):
        wants.append(tr.wants(k)[0])
        a = 1.0 if k < 400 else 0.5
        step = ModelStep(np.full((1, 1, 1), a), np.zeros((1, 1, 1)), np.ones(1, bool))
        tr.observe(k, y[None, k : k + 1], step, np.eye(1), np.zeros((1, 1)), y[None, k + 1 : k + 2])
    wants = np.array(wants)
    k_of = np.arange(start, n_steps - 1)
    assert wants[k_of < 200].all()  # the calibration period refreshes every step
    assert np.isfinite(tr.threshold).all()
    assert wants[(k_of > 210) & (k_of < 400)].mean() < 0.05  # the right model is kept
    assert wants[k_of > 410].all()  # the wrong one is refused at every step


def test_steady_wind_input_is_dropped_in_every_window():
    ds = load_sample("S1", history_s=10)  # DLC1: steady 10 m/s wind
    y = state_matrix(ds, "measurement")
    u = input_matrix(ds)
    x = Scaler.fit(y).transform(y).T
    uc = (u - u.mean(0)) / np.where(u.std(0) > 0, u.std(0), 1.0)
    w = WindowedDMDc(x, uc.T, WindowConfig(rank=6), DT)
    ms = w.identify(w.ends()[:300])
    assert ms.dropped[:, 1].all() and not ms.dropped[:, 0].any()
    assert np.all(ms.B[:, :, 1] == 0) and np.all(np.isfinite(ms.A))
    assert np.max(np.abs(np.linalg.eigvals(ms.A[0]))) < 2.0  # no blow-up


@pytest.mark.parametrize(
    "cfg,msg",
    [
        (dict(rank=0), "integer >= 1"),
        (dict(rank=6, window=6), "must be an integer larger than the rank"),
        (dict(method="qr"), "unknown identification method"),
        (dict(refresh="sometimes"), "unknown refresh policy"),
    ],
)
def test_bad_window_settings(cfg, msg):
    with pytest.raises(ConfigError, match=msg):
        WindowConfig(**cfg)


def test_bad_window_against_data(s5):
    x, u = s5["measurement"]
    with pytest.raises(ConfigError, match="larger than the state dimension"):
        WindowedDMDc(x, u, WindowConfig(rank=17, window=200), DT)
    with pytest.raises(ConfigError, match="longer than the record"):
        WindowedDMDc(x[:, :50], u[:, :49], WindowConfig(rank=6), DT)
    w = WindowedDMDc(x, u, WindowConfig(rank=6), DT)
    with pytest.raises(ConfigError, match="window ends must lie"):
        w.identify([10])


@pytest.mark.parametrize("k", [3, 40])  # LAPACK's inverse for small batches, the row loop else
def test_lower_inverse_matches_numpy(k):
    assert (k < window_solvers._SMALL_BATCH) == (k == 3)
    rng = np.random.default_rng(3)
    chol = np.tril(rng.standard_normal((k, 18, 18)))
    chol[:, np.arange(18), np.arange(18)] = rng.uniform(0.5, 3.0, (k, 18))
    ref = np.linalg.inv(chol)
    got = window_solvers._lower_inverse(chol)
    assert np.all(np.triu(got, 1) == 0)
    np.testing.assert_allclose(got, ref, rtol=1e-10, atol=1e-13 * np.abs(ref).max())


def _scaled_pivot_mask(g):
    # the conditioning test as defined: pivots of the Cholesky factor of D G D
    d = 1.0 / np.sqrt(np.einsum("kii->ki", g))
    piv = np.einsum("kii->ki", np.linalg.cholesky(g * d[:, :, None] * d[:, None, :]))
    return piv.min(axis=1) * window_solvers._PIVOT_RATIO > piv.max(axis=1)


def test_semi_normal_solve_matches_lstsq_from_well_to_ill_conditioned():
    # windows whose regressors range from independent to nearly collinear (pivot ratios of the
    # row-scaled Gram matrix from ~2 to ~1e4: with and without the correction step), every
    # third with a row 1e3 times larger: theta agrees with lstsq and the ok mask with its
    # definition (the unscaled pivots would flag ten of these windows)
    rng = np.random.default_rng(5)
    k, q, n, length = 60, 6, 4, 80
    omega = rng.standard_normal((k, q, length))
    mix = np.logspace(0, -4, k)[:, None]
    omega[:, 1] = omega[:, 0] + mix * omega[:, 1]
    omega[::3, 2] *= 1e3
    xp = rng.standard_normal((k, n, q)) @ omega + 1e-3 * rng.standard_normal((k, n, length))
    g = omega @ omega.transpose(0, 2, 1)
    theta, ok = window_solvers._theta_csne(omega, xp, 0.0, g, xp @ omega.transpose(0, 2, 1))
    np.testing.assert_array_equal(ok, _scaled_pivot_mask(g))
    assert ok.sum() >= 50
    for i in np.nonzero(ok)[0]:
        ref = np.linalg.lstsq(omega[i].T, xp[i].T, rcond=None)[0].T
        assert np.abs(theta[i] - ref).max() <= 1e-8 * np.abs(ref).max(), i


def test_semi_normal_solve_flags_rank_deficient_windows():
    rng = np.random.default_rng(6)
    omega = rng.standard_normal((5, 4, 30))
    omega[2, 3] = omega[2, 0]  # exactly collinear: not positive definite
    xp = rng.standard_normal((5, 3, 30))
    g = omega @ omega.transpose(0, 2, 1)
    _, ok = window_solvers._theta_csne(omega, xp, 0.0, g, xp @ omega.transpose(0, 2, 1))
    assert list(ok) == [True, True, False, True, True]


def _blas_threads():
    return [p["num_threads"] for p in threadpoolctl.threadpool_info() if p["user_api"] == "blas"]


@pytest.mark.parametrize("limit", [1, None])
def test_blas_threads_held_during_the_solve_and_restored(s5, monkeypatch, limit):
    x, u = s5["measurement"]
    found = _blas_threads()
    seen = []
    solve = windowed.identify_windows

    def spy(*args):
        seen.append(_blas_threads())
        return solve(*args)

    monkeypatch.setattr(windowed, "identify_windows", spy)
    monkeypatch.setattr(windowed, "BLAS_THREADS", limit)
    ends = np.arange(L - 1, L - 1 + 600)
    pooled = WindowedDMDc(x, u, WindowConfig(rank=6), DT, workers=2).identify(ends)
    serial = WindowedDMDc(x, u, WindowConfig(rank=6), DT, workers=1).identify(ends)
    want = [1] * len(found) if limit == 1 else found
    assert len(seen) == 6 and all(s == want for s in seen)
    assert _blas_threads() == found and windowed._limit_state["depth"] == 0
    for key in ("A", "B", "A_tilde", "B_tilde", "U_hat", "sigma_gap"):
        np.testing.assert_array_equal(getattr(pooled, key), getattr(serial, key))


def test_concurrent_solves_share_one_blas_limit(s5):
    x, u = s5["measurement"]
    found = _blas_threads()
    w = WindowedDMDc(x, u, WindowConfig(rank=6), DT, workers=2)
    ends = np.arange(L - 1, L - 1 + 700)
    with ThreadPoolExecutor(3) as ex:
        results = list(ex.map(lambda _: w.identify(ends), range(6)))
    assert _blas_threads() == found and windowed._limit_state["depth"] == 0
    for res in results[1:]:
        np.testing.assert_array_equal(res.A, results[0].A)


def test_record_layout_does_not_change_the_models(s5):
    x, u = s5["measurement"]
    ends = np.arange(L - 1, L + 300)
    c = WindowedDMDc(np.ascontiguousarray(x), np.ascontiguousarray(u), WindowConfig(), DT)
    f = WindowedDMDc(np.asfortranarray(x), np.asfortranarray(u), WindowConfig(), DT)
    a, b = c.identify(ends), f.identify(ends)
    np.testing.assert_array_equal(a.A, b.A)
    np.testing.assert_array_equal(a.dropped, b.dropped)


@pytest.mark.parametrize("workers", [0, -2, 1.5, True, "2"])
def test_bad_workers(s5, workers):
    x, u = s5["measurement"]
    with pytest.raises(ConfigError, match="workers must be an integer >= 1"):
        WindowedDMDc(x, u, WindowConfig(), DT, workers=workers)
